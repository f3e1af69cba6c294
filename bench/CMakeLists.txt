find_package(benchmark REQUIRED)
find_package(OpenMP REQUIRED)
file(GLOB POMONA_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
list(FILTER POMONA_BENCH_SOURCES EXCLUDE REGEX "_pcl_bench\\.cpp$")
# OpenMP so that the Eigen peers run on every core.
add_executable(pomona_bench ${POMONA_BENCH_SOURCES})
target_link_libraries(pomona_bench PRIVATE pomona benchmark::benchmark benchmark::benchmark_main
  OpenMP::OpenMP_CXX ${OpenCV_LIBS} Threads::Threads)
target_include_directories(pomona_bench PRIVATE ${CMAKE_SOURCE_DIR} ${OpenCV_INCLUDE_DIRS})
# Built and installed as `pomona-bench` (with the package: compare devices with POMONA_DEVICE).
set_target_properties(pomona_bench PROPERTIES OUTPUT_NAME pomona-bench)
install(TARGETS pomona_bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The torch peers are Python scripts of the source tree (skipped where it is absent).
target_compile_definitions(pomona_bench PRIVATE POMONA_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# OpenCV ximgproc (the WLS disparity filter) is the peer of the disparity refinement.
target_link_libraries(pomona_bench PRIVATE opencv_ximgproc)

# Benchmarks against PCL live in their own binary so PCL headers stay out of the rest.
file(GLOB POMONA_PCL_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_pcl_bench.cpp)
if(POMONA_PCL_BENCH_SOURCES)
  find_package(PCL REQUIRED COMPONENTS common filters kdtree search)
  add_executable(pomona_pcl_bench ${POMONA_PCL_BENCH_SOURCES})
  target_link_libraries(pomona_pcl_bench PRIVATE pomona benchmark::benchmark benchmark::benchmark_main ${PCL_LIBRARIES} Threads::Threads)
  target_compile_options(pomona_pcl_bench PRIVATE ${POMONA_PCL_ARCH})  # PCL's instruction set
  set_target_properties(pomona_pcl_bench PROPERTIES OUTPUT_NAME pomona-pcl-bench)
  install(TARGETS pomona_pcl_bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  target_include_directories(pomona_pcl_bench PRIVATE ${CMAKE_SOURCE_DIR} ${PCL_INCLUDE_DIRS})
  target_compile_definitions(pomona_pcl_bench PRIVATE ${PCL_DEFINITIONS})
endif()
