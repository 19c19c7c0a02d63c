#pragma once
// Left only for devices.cpp's include: what it gave (failed, the shared frame setup) is in
// options.hpp and frame_loader.hpp now. Delete with that include.

#include "options.hpp"
