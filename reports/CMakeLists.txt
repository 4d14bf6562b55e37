# interp_reports: HTML pages with PLplot figures, rendered from a mustache template built into
# the code (core, interp, steer).
pkg_check_modules(PLPLOT REQUIRED IMPORTED_TARGET plplot)
find_path(MUSTACHE_INCLUDE_DIR kainjow/mustache.hpp REQUIRED)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/report-template.cpp
  COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/report.html.mustache
          -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/report-template.cpp -P ${CMAKE_CURRENT_SOURCE_DIR}/embed-template.cmake
  DEPENDS report.html.mustache embed-template.cmake)
add_library(interp_reports STATIC
  figures.cpp
  steering.cpp
  report.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/report-template.cpp)
target_include_directories(interp_reports PRIVATE ${MUSTACHE_INCLUDE_DIR})
target_link_libraries(interp_reports PUBLIC interp_core interp interp_steer PRIVATE PkgConfig::PLPLOT)
