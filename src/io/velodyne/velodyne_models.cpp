// Laser tables of the Velodyne manuals (HDL-32E, VLP-16 and VLP-32C user manuals, appendix
// "laser firing sequence / vertical angles"), in the order lasers appear in a block.

#include "io/velodyne/velodyne_models.hpp"

#include <array>

namespace lidarq::velodyne {

namespace {

constexpr std::array<double, 32> kHdl32Elevation = {
    -30.67, -9.33, -29.33, -8.00, -28.00, -6.67, -26.67, -5.33, -25.33, -4.00, -24.00,
    -2.67,  -22.67, -1.33, -21.33, 0.00,  -20.00, 1.33,  -18.67, 2.67,  -17.33, 4.00,
    -16.00, 5.33,  -14.67, 6.67,  -13.33, 8.00,  -12.00, 9.33,  -10.67, 10.67};
constexpr std::array<double, 16> kVlp16Elevation = {-15, 1,  -13, 3,  -11, 5,  -9, 7,
                                                     -7,  9,  -5,  11, -3,  13, -1, 15};
constexpr std::array<double, 32> kVlp32cElevation = {
    -25.0,  -1.0,  -1.667, -15.639, -11.31, 0.0,   -0.667, -8.843, -7.254, 0.333, -0.333,
    -6.148, -5.333, 1.333, 0.667,   -4.0,   -4.667, 1.667, 1.0,    -3.667, -3.333, 3.333,
    2.333,  -2.667, -3.0,  7.0,     4.667,  -2.333, -2.0,  15.0,   10.333, -1.333};
// The VLP-32C's azimuth offsets as VeloView's rotCorrection (velodyne_decoder's table too).
constexpr std::array<double, 32> kVlp32cAzimuth = {
    -1.4, 4.2, -1.4, 1.4, -1.4, 1.4, -4.2, 1.4, -1.4, 4.2, -1.4, 1.4, -4.2, 1.4, -4.2, 1.4,
    -1.4, 4.2, -1.4, 4.2, -4.2, 1.4, -1.4, 1.4, -1.4, 1.4, -1.4, 4.2, -4.2, 1.4, -1.4, 1.4};

const std::array<Model, 3> kModels = {{
    {"HDL-32E", "hdl32", 0x21, 32, 1, 46.08, 0.002, kHdl32Elevation, {}},
    {"VLP-16", "vlp16", 0x22, 16, 2, 55.296, 0.002, kVlp16Elevation, {}},
    {"VLP-32C", "vlp32c", 0x28, 32, 1, 55.296, 0.004, kVlp32cElevation, kVlp32cAzimuth},
}};

}  // namespace

std::span<const Model> models() { return kModels; }

const Model* model_by_product_id(uint8_t id) {
  for (const Model& m : kModels)
    if (m.product_id == id) return &m;
  return nullptr;
}

const Model* model_by_sensor(const std::string& sensor) {
  for (const Model& m : kModels)
    if (sensor == m.sensor) return &m;
  return nullptr;
}

}  // namespace lidarq::velodyne
