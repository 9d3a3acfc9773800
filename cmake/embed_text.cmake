# Writes OUTPUT, a C++ header that defines the std::string_view NAME as the text of INPUT (a raw
# string literal): cmake -DINPUT=... -DNAME=... -DOUTPUT=... -P embed_text.cmake. The animation's
# page and app stay real HTML and JavaScript files (src/render/).
file(READ "${INPUT}" text)
string(FIND "${text}" ")DLOPLAN\"" clash)
if(NOT clash EQUAL -1)
  message(FATAL_ERROR "${INPUT} contains )DLOPLAN\", which would end its raw string literal")
endif()
file(WRITE "${OUTPUT}.tmp" "// Generated from ${INPUT} by cmake/embed_text.cmake: edit that file.
#pragma once
#include <string_view>
inline constexpr std::string_view ${NAME} = R\"DLOPLAN(${text})DLOPLAN\";
")
file(COPY_FILE "${OUTPUT}.tmp" "${OUTPUT}" ONLY_IF_DIFFERENT)
file(REMOVE "${OUTPUT}.tmp")
