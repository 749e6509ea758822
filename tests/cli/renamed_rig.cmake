# cmake -DIN=clip.bvh -DOUT_DIR=dir -P renamed_rig.cmake
# Writes OUT_DIR/db/renamed.bvh, IN with every joint renamed j0, j1, ... (names no table of
# motion/joint_names.h knows), and OUT_DIR/renamed.map, the joint map back to IN's names
# (`jN<TAB>NAME` per line): a rig that maps onto IN's only with the map.
file(STRINGS "${IN}" lines)
set(bvh "")
set(map "# renamed joint -> joint of the output rig\n")
set(index 0)
foreach(line IN LISTS lines)
  string(REGEX MATCH "^([ \t]*)(ROOT|JOINT)[ \t]+([^ \t]+)" found "${line}")
  if(found)
    set(name "${CMAKE_MATCH_3}")
    set(line "${CMAKE_MATCH_1}${CMAKE_MATCH_2} j${index}")
    string(APPEND map "j${index}\t${name}\n")
    math(EXPR index "${index} + 1")
  endif()
  string(APPEND bvh "${line}\n")
endforeach()
file(MAKE_DIRECTORY "${OUT_DIR}/db")
file(WRITE "${OUT_DIR}/db/renamed.bvh" "${bvh}")
file(WRITE "${OUT_DIR}/renamed.map" "${map}")
