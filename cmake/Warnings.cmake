# lidarq_warnings(target [extra flags...]): the project's warning flags on a target's own
# sources, and -Werror with LIDARQ_WERROR (CI's builds turn it on: .ci/run), so a warning
# fails CI rather than scrolling past. Off by default: a newer compiler's new warning must not
# stop a user's build.
option(LIDARQ_WERROR "Treat compiler warnings as errors" OFF)

# GCC 12's -Wrestrict misfires on `"literal" + std::string(...)` at -O2 and above ("accessing
# 9223372036854775810 or more bytes"; GCC bug 105329, fixed in 13): off there, or -Werror would
# fail on correct code wherever a message is built that way.
set(LIDARQ_WARNING_EXCEPTIONS)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  set(LIDARQ_WARNING_EXCEPTIONS -Wno-restrict)
endif()

function(lidarq_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra ${ARGN} ${LIDARQ_WARNING_EXCEPTIONS})
  if(LIDARQ_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
