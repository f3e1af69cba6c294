find_package(GTest REQUIRED)
include(GoogleTest)

# Two binaries of GoogleTest cases; ctest runs each case on its own with the Khronos validation
# layer on, and the shared fixture fails a test on any message:
#  - pomona_core_tests: what links the lean core alone (tests/kernels, tests/runtime,
#    tests/matcher): every op against its host reference on both backends, the runtime, the
#    shipped fruitlet model's golden pairs. It travels in tools/gpu-check.sh's pack, so it finds
#    the models and the source tree at run time and has no OpenCV or PCL in it.
#  - pomona_tests: the pipeline and the CLI (tests/pipeline, tests/cli_test.cpp) and the
#    references' comparisons with OpenCV (*_opencv_test.cpp).
file(GLOB_RECURSE POMONA_CORE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/kernels/*_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/runtime/*_test.cpp ${CMAKE_CURRENT_SOURCE_DIR}/matcher/*_test.cpp)
list(FILTER POMONA_CORE_TEST_SOURCES EXCLUDE REGEX "_(pcl|opencv)_test\\.cpp$")
file(GLOB_RECURSE POMONA_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
list(FILTER POMONA_TEST_SOURCES EXCLUDE REGEX "_pcl_test\\.cpp$")
list(REMOVE_ITEM POMONA_TEST_SOURCES ${POMONA_CORE_TEST_SOURCES})
file(GLOB_RECURSE POMONA_PCL_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_pcl_test.cpp)
# The sanitizer build (.ci/run) runs only the tests tests/sanitize-tests.txt names: it compiles
# only the files that define one of them.
function(pomona_sanitized_only var)
  file(READ ${CMAKE_CURRENT_SOURCE_DIR}/sanitize-tests.txt pattern)
  string(STRIP "${pattern}" pattern)
  set(kept)
  foreach(src IN LISTS ${var})
    file(STRINGS ${src} cases REGEX "^(TEST|TEST_F)\\(")
    foreach(c IN LISTS cases)
      string(REGEX REPLACE "^TEST(_F)?\\(([A-Za-z0-9_]+), *([A-Za-z0-9_]+).*" "\\2.\\3" name "${c}")
      if(name MATCHES "${pattern}")
        list(APPEND kept ${src})
        break()
      endif()
    endforeach()
  endforeach()
  set(${var} ${kept} PARENT_SCOPE)
endfunction()
if(POMONA_SANITIZE)
  pomona_sanitized_only(POMONA_TEST_SOURCES)
  pomona_sanitized_only(POMONA_CORE_TEST_SOURCES)
endif()

add_library(pomona_test_harness STATIC harness.cpp)
target_link_libraries(pomona_test_harness PUBLIC pomona_core GTest::gtest)
target_include_directories(pomona_test_harness PUBLIC ${CMAKE_SOURCE_DIR})

add_executable(pomona_core_tests ${POMONA_CORE_TEST_SOURCES})
target_link_libraries(pomona_core_tests PRIVATE pomona_test_harness GTest::gtest_main)

add_executable(pomona_tests ${POMONA_TEST_SOURCES})
# ximgproc: OpenCV's WLS disparity filter is the peer of the refinement (stereo_refine_test).
target_link_libraries(pomona_tests PRIVATE pomona pomona_test_harness GTest::gtest_main nlohmann_json::nlohmann_json
  ${OpenCV_LIBS} opencv_ximgproc ZLIB::ZLIB PNG::PNG)  # zlib, libpng: PNGs of chosen filters, interlaced ones
target_include_directories(pomona_tests PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(pomona_tests PRIVATE POMONA_CLI="$<TARGET_FILE:pomona_cli>")
add_dependencies(pomona_tests pomona_cli)

# Tests that compare against PCL are their own binary so PCL headers stay out of the rest.
if(POMONA_PCL_TEST_SOURCES)
  find_package(PCL REQUIRED COMPONENTS common filters kdtree search registration)
  add_executable(pomona_pcl_tests ${POMONA_PCL_TEST_SOURCES} harness.cpp)
  target_link_libraries(pomona_pcl_tests PRIVATE pomona GTest::gtest GTest::gtest_main ${PCL_LIBRARIES})
  target_include_directories(pomona_pcl_tests PRIVATE ${CMAKE_SOURCE_DIR} ${PCL_INCLUDE_DIRS})
  target_compile_options(pomona_pcl_tests PRIVATE ${POMONA_PCL_ARCH})  # PCL's instruction set
  target_compile_definitions(pomona_pcl_tests PRIVATE ${PCL_DEFINITIONS})
  gtest_discover_tests(pomona_pcl_tests DISCOVERY_MODE PRE_TEST
    PROPERTIES ENVIRONMENT "POMONA_VALIDATION=1" TIMEOUT 600)
endif()

# POMONA_REQUIRE_PEERS: here the PyTorch peers must run (a pack leaves them out).
foreach(t pomona_core_tests pomona_tests)
  gtest_discover_tests(${t} DISCOVERY_MODE PRE_TEST
    PROPERTIES ENVIRONMENT "POMONA_VALIDATION=1;POMONA_REQUIRE_PEERS=1" TIMEOUT 600)
endforeach()

# README's Slurm job array on a single-node Slurm cluster started by the test (exit 77: no Slurm).
add_test(NAME Slurm.JobArrayEqualsOneBatch
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm/check.sh $<TARGET_FILE_DIR:pomona_cli> ${CMAKE_SOURCE_DIR})
set_tests_properties(Slurm.JobArrayEqualsOneBatch PROPERTIES ENVIRONMENT "POMONA_VALIDATION=1;POMONA_REQUIRE_PEERS=1"
  SKIP_RETURN_CODE 77 TIMEOUT 600)

# The installed package: find_package(Pomona) from another project, binaries run from /tmp.
add_test(NAME Install.FindPackageConsumer
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/check.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(Install.FindPackageConsumer PROPERTIES ENVIRONMENT "POMONA_VALIDATION=1" TIMEOUT 300)

# Without any Vulkan driver the native CPU backend is still there; asking for a Vulkan device
# then gives one clear line and exit code 2.
add_test(NAME Cli.NoVulkanDriver COMMAND sh -c
  "out=$(VK_DRIVER_FILES=/nonexistent.json VK_ICD_FILENAMES=/nonexistent.json POMONA_DEVICE=llvmpipe \"$0\" devices 2>&1); code=$?; echo \"$out\"; [ $code -eq 2 ] && [ $(echo \"$out\" | wc -l) -eq 1 ] && echo \"$out\" | grep -q 'no Vulkan device found: install' && env -u POMONA_DEVICE VK_DRIVER_FILES=/nonexistent.json VK_ICD_FILENAMES=/nonexistent.json \"$0\" devices --json | grep -q '\"type\": \"cpu-native\"'"
  $<TARGET_FILE:pomona_cli>)

# The training code (tools/train, PyTorch): a few pre-training and matcher steps on tiny data,
# sparse-conv vs dense conv3d, export round trip. Debian's python3 (python3-torch).
find_program(POMONA_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(POMONA_PYTHON)
  add_test(NAME Train.PythonUnitTests
    COMMAND ${POMONA_PYTHON} -m unittest discover -s ${CMAKE_SOURCE_DIR}/tools/train -p "test_*.py")
  set_tests_properties(Train.PythonUnitTests PROPERTIES TIMEOUT 600)
endif()

# The op tests run every Vulkan op under both schedules themselves (DeviceTest::ForEachBackend);
# here the whole extraction under the GPU schedules gives the native backend's clouds.
add_test(NAME Schedule.GpuShapesExtractAsNative COMMAND pomona_tests "--gtest_filter=DeviceTest.ExtractionNativeMatchesVulkan")
set_tests_properties(Schedule.GpuShapesExtractAsNative PROPERTIES
  ENVIRONMENT "POMONA_VALIDATION=1;POMONA_SCHEDULE=gpu" TIMEOUT 600)
