# Google Benchmark programs; never registered with CTest. Run: build/dev/bench/<name>_bench
file(GLOB benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(file ${benches})
  get_filename_component(stem ${file} NAME_WE)
  string(REGEX REPLACE "_bench$" "" lib ${stem})
  if(TARGET lvmagp_${lib})
    lvmagp_bench(${lib} DEPENDS lvmagp_${lib})
  endif()
endforeach()
# The guider's and the instrument actors' benchmarks run over the simulated observatory.
foreach(lib agp instruments)
  if(TARGET ${lib}_bench)
    target_link_libraries(${lib}_bench PRIVATE lvmagp_sim_devices)
  endif()
endforeach()
# The GigE camera's benchmark runs lvm.<tel>.agcam over it.
if(TARGET devices_aravis_bench)
  # RealTimeWorld (tests/support) runs its operations through run_on_thread, which asserts.
  target_link_libraries(devices_aravis_bench PRIVATE lvmagp_instruments GTest::gtest)
endif()
# Detection benchmark (owner: image detection): links the renderer's library for LVM frames.
if(TARGET lvmagp_sim)
  lvmagp_bench(detect DEPENDS lvmagp_image lvmagp_sim)
endif()
