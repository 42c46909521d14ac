# Google Benchmark programs; never registered with CTest. Run: build/dev/bench/<name>_bench
file(GLOB benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(file ${benches})
  get_filename_component(stem ${file} NAME_WE)
  string(REGEX REPLACE "_bench$" "" lib ${stem})
  if(TARGET lvmagp_${lib})
    lvmagp_bench(${lib} DEPENDS lvmagp_${lib})
  endif()
endforeach()
