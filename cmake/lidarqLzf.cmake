# lidarq::lzf, the LZF library PCD's binary_compressed data needs (Debian: liblzf-dev, which
# puts lzf.h in liblzf/). An imported target rather than a path, so that the installed package
# finds it again where it is used: lidarqConfig.cmake includes this file too. Defines nothing
# when LZF is missing; the includer says so.
if(NOT TARGET lidarq::lzf)
  find_path(LIDARQ_LZF_INCLUDE_DIR lzf.h PATH_SUFFIXES liblzf)
  find_library(LIDARQ_LZF_LIBRARY lzf)
  if(LIDARQ_LZF_INCLUDE_DIR AND LIDARQ_LZF_LIBRARY)
    add_library(lidarq::lzf UNKNOWN IMPORTED)
    set_target_properties(lidarq::lzf PROPERTIES
      IMPORTED_LOCATION "${LIDARQ_LZF_LIBRARY}"
      INTERFACE_INCLUDE_DIRECTORIES "${LIDARQ_LZF_INCLUDE_DIR}")
  endif()
endif()
