find_package(benchmark REQUIRED)
# Two bench binaries over one set of op benches (compiled once, an object library):
#  - pomona-core-bench links the lean core alone (and Google Benchmark): the ops, the GEMMs
#    beside Eigen, the sparse convolutions, the shape encoder and the matcher. It travels in
#    tools/gpu-check.sh's pack; the encoder runs on the shipped model's golden clouds there.
#  - pomona-bench adds the pipeline's benches beside their OpenCV peers (bilateral, the whole
#    capture) and reads a dataset's clouds for the encoder ($POMONA_BENCH_CLOUDS).
set(POMONA_CORE_BENCH_SOURCES add_bench.cpp gemm_bench.cpp softmax_bench.cpp sparse_conv_bench.cpp
  encoder_bench.cpp matcher_bench.cpp bench_clouds_golden.cpp heap_policy_bench.cpp)
add_library(pomona_core_bench_objs OBJECT ${POMONA_CORE_BENCH_SOURCES})
target_link_libraries(pomona_core_bench_objs PUBLIC pomona_core benchmark::benchmark Threads::Threads)
target_include_directories(pomona_core_bench_objs PUBLIC ${CMAKE_SOURCE_DIR})

add_executable(pomona_core_bench bench_clouds_core.cpp)
target_link_libraries(pomona_core_bench PRIVATE pomona_core_bench_objs benchmark::benchmark_main)
set_target_properties(pomona_core_bench PROPERTIES OUTPUT_NAME pomona-core-bench)

add_executable(pomona_bench bilateral_bench.cpp extract_bench.cpp bench_clouds_dataset.cpp)
target_link_libraries(pomona_bench PRIVATE pomona pomona_core_bench_objs benchmark::benchmark_main
  ${OpenCV_LIBS} opencv_ximgproc Threads::Threads)
target_include_directories(pomona_bench PRIVATE ${OpenCV_INCLUDE_DIRS})
# Built and installed as `pomona-bench` (with the package: compare devices with POMONA_DEVICE).
set_target_properties(pomona_bench PROPERTIES OUTPUT_NAME pomona-bench)
install(TARGETS pomona_bench pomona_core_bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Benchmarks against PCL live in their own binary so PCL headers stay out of the rest.
file(GLOB POMONA_PCL_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_pcl_bench.cpp)
if(POMONA_PCL_BENCH_SOURCES)
  find_package(PCL REQUIRED COMPONENTS common filters kdtree search)
  add_executable(pomona_pcl_bench ${POMONA_PCL_BENCH_SOURCES} heap_policy_bench.cpp)
  target_link_libraries(pomona_pcl_bench PRIVATE pomona benchmark::benchmark benchmark::benchmark_main ${PCL_LIBRARIES} Threads::Threads)
  target_compile_options(pomona_pcl_bench PRIVATE ${POMONA_PCL_ARCH})  # PCL's instruction set
  set_target_properties(pomona_pcl_bench PROPERTIES OUTPUT_NAME pomona-pcl-bench)
  install(TARGETS pomona_pcl_bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  target_include_directories(pomona_pcl_bench PRIVATE ${CMAKE_SOURCE_DIR} ${PCL_INCLUDE_DIRS})
  target_compile_definitions(pomona_pcl_bench PRIVATE ${PCL_DEFINITIONS})
endif()
