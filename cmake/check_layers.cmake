# Fails when a source of src/ includes a file of another directory by relative path ("../pipeline/x.hpp"):
# a layer's private headers are its own; what another layer may use is a public header (include/maghead/).
# Run by the maghead_layer_check target (src/CMakeLists.txt) with -DLIST=file (one path a line) -DSTAMP=file.
file(STRINGS ${LIST} FILES)
set(bad "")
foreach(f IN LISTS FILES)
  file(STRINGS ${f} lines REGEX "^[ \t]*#[ \t]*include[ \t]*\"\\.\\./")
  foreach(l IN LISTS lines)
    string(STRIP "${l}" l)
    string(APPEND bad "\n  ${f}: ${l}")
  endforeach()
endforeach()
if(bad)
  message(FATAL_ERROR "layering: relative include into another directory (use the public header of a lower "
                      "layer, see docs/architecture.md):${bad}")
endif()
file(TOUCH ${STAMP})
