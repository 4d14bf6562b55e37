# interp_reports: HTML pages with PLplot figures, rendered from mustache templates built into
# the code (core, interp, steer).
pkg_check_modules(PLPLOT REQUIRED IMPORTED_TARGET plplot)
find_path(MUSTACHE_INCLUDE_DIR kainjow/mustache.hpp REQUIRED)
# The pages' templates: the report (index.html), a neuron's evidence page, and the two partials
# both use (the style sheet, a neuron's card).
set(templates report.html.mustache:kReportTemplate neuron.html.mustache:kNeuronTemplate card.mustache:kCardPartial
              style.css:kStylePartial)
set(template_sources)
foreach(t IN LISTS templates)
  string(REPLACE ":" ";" parts ${t})
  list(GET parts 0 file)
  list(GET parts 1 name)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/${file}.cpp)
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/${file} -DOUTPUT=${out} -DNAME=${name}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/embed-template.cmake
    DEPENDS ${file} embed-template.cmake)
  list(APPEND template_sources ${out})
endforeach()
add_library(interp_reports STATIC
  figures.cpp
  steering.cpp
  report.cpp
  ${template_sources})
target_include_directories(interp_reports PRIVATE ${MUSTACHE_INCLUDE_DIR})
target_link_libraries(interp_reports PUBLIC interp_core interp interp_steer PRIVATE PkgConfig::PLPLOT)
