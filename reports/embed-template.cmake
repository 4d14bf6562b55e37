# Turns report.html.mustache into a C++ source holding it as a string, so the binary needs no
# data files at run time.
file(READ "${INPUT}" content)
file(WRITE "${OUTPUT}" "// Generated from reports/report.html.mustache; do not edit.\nnamespace interp::reports {\nextern const char* const kReportTemplate;\nconst char* const kReportTemplate = R\"TEMPLATE(${content})TEMPLATE\";\n}\n")
