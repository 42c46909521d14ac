# Compiles the files of a folder into a library as bytes, so a binary serves them with no file on
# disk (lvmagp web's page and its vendored uPlot; src/web/assets.hpp is the C++ side).
#
# lvmagp_embed_assets(<target> DIR <dir> [NAMESPACE <ns>])
#   At build time writes ${CMAKE_CURRENT_BINARY_DIR}/<target>_assets.cpp (never into the source
#   tree) defining, in namespace <ns> (default lvmagp::web), find_asset() and all_assets() over
#   every file under <dir>: <dir>/index.html is served as "/", any other file as
#   "/assets/<path relative to <dir>>". Files whose name starts with "." or ends with "~" (editor
#   leftovers) are skipped. An edited file rebuilds the .cpp; an added or removed one re-runs
#   CMake (CONFIGURE_DEPENDS), which updates the list.
#   Content types go by extension (content_type_of below); unknown ones are
#   application/octet-stream.
#
# The same file is the generator: CMake runs it with -P and EMBED_DIR, EMBED_OUT, EMBED_NAMESPACE.

function(lvmagp_embed_assets target)
  cmake_parse_arguments(ARG "" "DIR;NAMESPACE" "" ${ARGN})
  if(NOT ARG_DIR)
    message(FATAL_ERROR "lvmagp_embed_assets(${target}): DIR is required")
  endif()
  if(NOT ARG_NAMESPACE)
    set(ARG_NAMESPACE lvmagp::web)
  endif()
  get_filename_component(dir ${ARG_DIR} ABSOLUTE)
  file(GLOB_RECURSE files CONFIGURE_DEPENDS ${dir}/*)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/${target}_assets.cpp)
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DEMBED_DIR=${dir} -DEMBED_OUT=${out} -DEMBED_NAMESPACE=${ARG_NAMESPACE}
            -P ${CMAKE_CURRENT_FUNCTION_LIST_FILE}
    DEPENDS ${files} ${CMAKE_CURRENT_FUNCTION_LIST_FILE}
    COMMENT "Embedding ${dir} into ${target}"
    VERBATIM)
  get_target_property(type ${target} TYPE)
  if(type STREQUAL "INTERFACE_LIBRARY")
    # lvmagp_library() makes an INTERFACE library of a folder with no .cpp yet, and an INTERFACE
    # library compiles nothing: the bytes then go into a static library of their own.
    add_library(${target}_assets STATIC ${out})
    target_include_directories(${target}_assets PRIVATE
      $<TARGET_PROPERTY:${target},INTERFACE_INCLUDE_DIRECTORIES>)
    lvmagp_target_defaults(${target}_assets)
    target_link_libraries(${target} INTERFACE ${target}_assets)
  else()
    target_sources(${target} PRIVATE ${out})
  endif()
endfunction()

# The Content-Type header for a file name (by its extension, case-insensitive).
function(lvmagp_content_type_of name out_var)
  get_filename_component(ext "${name}" LAST_EXT)
  string(TOLOWER "${ext}" ext)
  set(utf8 "; charset=utf-8")
  if(ext STREQUAL ".html" OR ext STREQUAL ".htm")
    set(type "text/html${utf8}")
  elseif(ext STREQUAL ".js" OR ext STREQUAL ".mjs")
    set(type "text/javascript${utf8}")
  elseif(ext STREQUAL ".css")
    set(type "text/css${utf8}")
  elseif(ext STREQUAL ".json")
    set(type "application/json")
  elseif(ext STREQUAL ".svg")
    set(type "image/svg+xml")
  elseif(ext STREQUAL ".png")
    set(type "image/png")
  elseif(ext STREQUAL ".ico")
    set(type "image/x-icon")
  elseif(ext STREQUAL ".md" OR ext STREQUAL ".txt" OR ext STREQUAL "")
    # "" is LICENSE, README and the like.
    set(type "text/plain${utf8}")
  else()
    set(type "application/octet-stream")
  endif()
  set(${out_var} "${type}" PARENT_SCOPE)
endfunction()

# Script mode: writes EMBED_OUT from the files under EMBED_DIR.
function(lvmagp_embed_assets_generate dir out ns)
  file(GLOB_RECURSE files RELATIVE ${dir} ${dir}/*)
  list(SORT files)
  set(arrays "")
  set(table "")
  set(index 0)
  foreach(rel ${files})
    get_filename_component(name "${rel}" NAME)
    if(name MATCHES "^[.]" OR name MATCHES "~$")
      continue()
    endif()
    if(rel MATCHES "[\"\\\\]")
      message(FATAL_ERROR "lvmagp_embed_assets: ${rel}: a quote or backslash in a file name")
    endif()
    if(rel STREQUAL "index.html")
      set(path "/")
    else()
      set(path "/assets/${rel}")
    endif()
    lvmagp_content_type_of("${rel}" type)
    file(READ ${dir}/${rel} hex HEX)
    string(LENGTH "${hex}" hex_length)
    math(EXPR size "${hex_length} / 2")
    # Char literals ('\x89') are of type char whatever its signedness, so the arrays are constexpr
    # char and the table needs no cast; 16 bytes (32 hex digits) a line.
    string(REPEAT "[0-9a-f]" 32 line_pattern)
    string(REGEX REPLACE "(${line_pattern})" "\\1\n" hex "${hex}")
    string(REGEX REPLACE "([0-9a-f][0-9a-f])" "'\\\\x\\1'," bytes "${hex}")
    string(REPLACE "\n" "\n    " bytes "${bytes}")
    if(size EQUAL 0)
      set(bytes "'\\0'")  # no zero-length arrays in C++; the view's size stays 0
    endif()
    string(APPEND arrays "// ${rel}\nconstexpr char asset_${index}[] = {\n    ${bytes}};\n")
    string(APPEND table "    {\"${path}\", \"${type}\", {asset_${index}, ${size}}},\n")
    math(EXPR index "${index} + 1")
  endforeach()
  if(index EQUAL 0)
    message(FATAL_ERROR "lvmagp_embed_assets: no files under ${dir}")
  endif()
  file(WRITE ${out}.tmp "\
// Generated by cmake/embed_assets.cmake from ${dir}; do not edit.
#include <algorithm>
#include <span>
#include <string_view>

#include \"web/assets.hpp\"

namespace ${ns} {
namespace {

${arrays}
constexpr Asset assets[] = {
${table}};

}  // namespace

const Asset* find_asset(std::string_view path) {
  const auto* it = std::find_if(std::begin(assets), std::end(assets),
                                [path](const Asset& a) { return a.path == path; });
  return it == std::end(assets) ? nullptr : it;
}

std::span<const Asset> all_assets() { return assets; }

}  // namespace ${ns}
")
  # Only a changed file touches the output, so an unchanged asset set recompiles nothing.
  file(COPY_FILE ${out}.tmp ${out} ONLY_IF_DIFFERENT)
  file(REMOVE ${out}.tmp)
endfunction()

if(CMAKE_SCRIPT_MODE_FILE AND DEFINED EMBED_OUT)
  lvmagp_embed_assets_generate(${EMBED_DIR} ${EMBED_OUT} ${EMBED_NAMESPACE})
endif()
