# Turns a text file into a C++ source that defines `const char cadence::sync::detail::<NAME>[]` holding
# the file's bytes as a raw string literal (used for the report's HTML template).
#   cmake -DINPUT=file.html -DOUTPUT=file.cpp -DNAME=kReportTemplate -P embed_template.cmake
file(READ "${INPUT}" content)
set(delimiter "cadence_embed")
string(FIND "${content}" ")${delimiter}\"" clash)
if(NOT clash EQUAL -1)
  message(FATAL_ERROR "${INPUT} contains the raw-string delimiter )${delimiter}\"")
endif()
file(WRITE "${OUTPUT}.tmp"
  "// Generated from ${INPUT} by embed_template.cmake; edit the template, not this file.\n"
  "namespace cadence::sync::detail {\n"
  "extern const char ${NAME}[];\n"
  "const char ${NAME}[] = R\"${delimiter}(${content})${delimiter}\";\n"
  "}  // namespace cadence::sync::detail\n")
file(RENAME "${OUTPUT}.tmp" "${OUTPUT}")
