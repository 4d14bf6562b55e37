# Turns a template file (INPUT) into a C++ source (OUTPUT) holding it as the string NAME, so the
# binary needs no data files at run time.
file(READ "${INPUT}" content)
get_filename_component(source "${INPUT}" NAME)
file(WRITE "${OUTPUT}" "// Generated from reports/${source}; do not edit.\nnamespace interp::reports {\nextern const char* const ${NAME};\nconst char* const ${NAME} = R\"TEMPLATE(${content})TEMPLATE\";\n}\n")
