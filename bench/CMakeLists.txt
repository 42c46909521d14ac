# Google Benchmark programs; never registered with CTest. Run: build/dev/bench/<name>_bench
file(GLOB benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(file ${benches})
  get_filename_component(stem ${file} NAME_WE)
  string(REGEX REPLACE "_bench$" "" lib ${stem})
  if(TARGET lvmagp_${lib})
    lvmagp_bench(${lib} DEPENDS lvmagp_${lib})
  endif()
endforeach()
# Detection benchmark (owner: image detection): links the renderer's library for LVM frames.
if(TARGET lvmagp_sim)
  lvmagp_bench(detect DEPENDS lvmagp_image lvmagp_sim)
  target_compile_definitions(detect_bench PRIVATE LVMAGP_BENCH_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
endif()
