# The report's templates, built into the code: report.html.mustache (index.html), the neuron
# page, and the two partials both use (the style sheet, a neuron's card). Included by
# reports/CMakeLists.txt and by the fuzz build; sets REPORT_TEMPLATE_SOURCES to the generated
# sources, written under OUT_DIR.
function(interp_report_templates out_dir)
  set(dir ${CMAKE_CURRENT_FUNCTION_LIST_DIR})
  set(sources)
  foreach(t report.html.mustache:kReportTemplate neuron.html.mustache:kNeuronTemplate card.mustache:kCardPartial
            style.css:kStylePartial)
    string(REPLACE ":" ";" parts ${t})
    list(GET parts 0 file)
    list(GET parts 1 name)
    set(out ${out_dir}/${file}.cpp)
    add_custom_command(
      OUTPUT ${out}
      COMMAND ${CMAKE_COMMAND} -DINPUT=${dir}/${file} -DOUTPUT=${out} -DNAME=${name} -P ${dir}/embed-template.cmake
      DEPENDS ${dir}/${file} ${dir}/embed-template.cmake)
    list(APPEND sources ${out})
  endforeach()
  set(REPORT_TEMPLATE_SOURCES ${sources} PARENT_SCOPE)
endfunction()
