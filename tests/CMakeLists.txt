find_package(GTest REQUIRED)
include(GoogleTest)

# Every tests/**/*_test.cpp goes into one binary; ctest runs each test case on its own with
# the Khronos validation layer on, and the shared fixture fails a test on any message.
file(GLOB_RECURSE POMONA_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
list(FILTER POMONA_TEST_SOURCES EXCLUDE REGEX "_pcl_test\\.cpp$")
file(GLOB_RECURSE POMONA_PCL_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_pcl_test.cpp)
# The sanitizer build (.ci/run) runs only the tests tests/sanitize-tests.txt names: it compiles
# only the files that define one of them.
if(POMONA_SANITIZE)
  file(READ ${CMAKE_CURRENT_SOURCE_DIR}/sanitize-tests.txt POMONA_SANITIZE_PATTERN)
  string(STRIP "${POMONA_SANITIZE_PATTERN}" POMONA_SANITIZE_PATTERN)
  set(POMONA_SANITIZED_SOURCES)
  foreach(src IN LISTS POMONA_TEST_SOURCES)
    file(STRINGS ${src} cases REGEX "^(TEST|TEST_F)\\(")
    foreach(c IN LISTS cases)
      string(REGEX REPLACE "^TEST(_F)?\\(([A-Za-z0-9_]+), *([A-Za-z0-9_]+).*" "\\2.\\3" name "${c}")
      if(name MATCHES "${POMONA_SANITIZE_PATTERN}")
        list(APPEND POMONA_SANITIZED_SOURCES ${src})
        break()
      endif()
    endforeach()
  endforeach()
  set(POMONA_TEST_SOURCES ${POMONA_SANITIZED_SOURCES})
endif()
add_executable(pomona_tests ${POMONA_TEST_SOURCES} harness.cpp)
# ximgproc: OpenCV's WLS disparity filter is the peer of the refinement (stereo_refine_test).
target_link_libraries(pomona_tests PRIVATE pomona GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json
  ${OpenCV_LIBS} opencv_ximgproc)
target_include_directories(pomona_tests PRIVATE ${CMAKE_SOURCE_DIR} ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(pomona_tests PRIVATE POMONA_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  POMONA_CLI="$<TARGET_FILE:pomona_cli>")
add_dependencies(pomona_tests pomona_cli)

# Tests that compare against PCL are their own binary so PCL headers stay out of the rest.
if(POMONA_PCL_TEST_SOURCES)
  find_package(PCL REQUIRED COMPONENTS common filters kdtree search registration)
  add_executable(pomona_pcl_tests ${POMONA_PCL_TEST_SOURCES} harness.cpp)
  target_link_libraries(pomona_pcl_tests PRIVATE pomona GTest::gtest GTest::gtest_main ${PCL_LIBRARIES})
  target_include_directories(pomona_pcl_tests PRIVATE ${CMAKE_SOURCE_DIR} ${PCL_INCLUDE_DIRS})
  target_compile_options(pomona_pcl_tests PRIVATE ${POMONA_PCL_ARCH})  # PCL's instruction set
  target_compile_definitions(pomona_pcl_tests PRIVATE ${PCL_DEFINITIONS} POMONA_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(pomona_pcl_tests DISCOVERY_MODE PRE_TEST
    PROPERTIES ENVIRONMENT "POMONA_VALIDATION=1" TIMEOUT 600)
endif()

gtest_discover_tests(pomona_tests DISCOVERY_MODE PRE_TEST
  PROPERTIES ENVIRONMENT "POMONA_VALIDATION=1" TIMEOUT 600)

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

# The GPU launch shapes (runtime/schedule.h) on whatever device runs the suite: the element-wise
# kernels give the same results with 256-wide workgroups and fewer elements per invocation, the
# sparse convolution with its GPU tile (4 rows x 2 channel groups, 128 per workgroup).
add_test(NAME Schedule.GpuShapesGiveTheSameResults COMMAND pomona_tests
  "--gtest_filter=DeviceTest.Add*:DeviceTest.Backproject*:DeviceTest.Bilateral*:DeviceTest.Discontinuity*:DeviceTest.LrCheck*:DeviceTest.RadiusOutlier*:DeviceTest.CoordHash*:DeviceTest.KernelMap*:DeviceTest.ExtractionNativeMatchesVulkan:Sizes/DiscontinuityTest.*:Cases/SparseConvTest.MatchesReference*")
set_tests_properties(Schedule.GpuShapesGiveTheSameResults PROPERTIES
  ENVIRONMENT "POMONA_VALIDATION=1;POMONA_SCHEDULE=gpu" TIMEOUT 600)
