# interp_reports: HTML pages with PLplot figures, rendered from mustache templates built into
# the code (core, interp, steer).
pkg_check_modules(PLPLOT REQUIRED IMPORTED_TARGET plplot)
find_path(MUSTACHE_INCLUDE_DIR kainjow/mustache.hpp REQUIRED)
include(templates.cmake)
interp_report_templates(${CMAKE_CURRENT_BINARY_DIR})
add_library(interp_reports STATIC
  figures.cpp
  steering.cpp
  report.cpp
  ${REPORT_TEMPLATE_SOURCES})
target_include_directories(interp_reports PRIVATE ${MUSTACHE_INCLUDE_DIR})
target_link_libraries(interp_reports PUBLIC interp_core interp interp_steer PRIVATE PkgConfig::PLPLOT)
