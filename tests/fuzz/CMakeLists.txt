# libFuzzer targets for every file reader. Two ways in:
#  - -DPOMONA_FUZZ=ON (tools/fuzz.sh): the top-level CMakeLists.txt includes this folder and
#    nothing else (no Vulkan, glslang or PCL); the readers are built here, instrumented for
#    coverage, so libFuzzer can search.
#  - the clang sanitizer build (-DPOMONA_SANITIZE=ON, CI): the targets link the ASan+UBSan
#    libpomona, without coverage, which is all `ctest -R Fuzz.Replay` (the kept corpora) needs.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz targets need clang (libFuzzer): configure with CC=clang CXX=clang++")
endif()

if(POMONA_FUZZ)
  find_package(nlohmann_json 3 REQUIRED)
  find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
  find_package(yaml-cpp REQUIRED)
  find_package(PNG REQUIRED)

  set(POMONA_FUZZ_SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=undefined)

  # Just the reader sources (and what they call), instrumented for coverage but without
  # libFuzzer's main.
  add_library(pomona_fuzz_readers STATIC
    ${CMAKE_SOURCE_DIR}/pipeline/capture/camera_info.cpp
    ${CMAKE_SOURCE_DIR}/pipeline/capture/camera_info_opencv.cpp
    ${CMAKE_SOURCE_DIR}/pipeline/capture/camera_info_ros.cpp
    ${CMAKE_SOURCE_DIR}/pipeline/capture/capture.cpp
    ${CMAKE_SOURCE_DIR}/pipeline/capture/dataset.cpp
    ${CMAKE_SOURCE_DIR}/pipeline/capture/file_util.cpp
    ${CMAKE_SOURCE_DIR}/pipeline/capture/labels.cpp
    ${CMAKE_SOURCE_DIR}/pipeline/capture/mask.cpp
    ${CMAKE_SOURCE_DIR}/pipeline/capture/pfm.cpp
    ${CMAKE_SOURCE_DIR}/pipeline/capture/png_rows.cpp
    ${CMAKE_SOURCE_DIR}/pipeline/capture/ply.cpp
    ${CMAKE_SOURCE_DIR}/pipeline/capture/rle.cpp
    ${CMAKE_SOURCE_DIR}/pipeline/capture/trackplant_import.cpp
    ${CMAKE_SOURCE_DIR}/pipeline/synth/params.cpp
    ${CMAKE_SOURCE_DIR}/runtime/weights.cpp)
  target_include_directories(pomona_fuzz_readers PUBLIC ${CMAKE_SOURCE_DIR} ${OpenCV_INCLUDE_DIRS})
  target_compile_options(pomona_fuzz_readers PUBLIC ${POMONA_FUZZ_SANITIZE} -g -O1
    PRIVATE -fsanitize=fuzzer-no-link)
  target_link_libraries(pomona_fuzz_readers PUBLIC ${OpenCV_LIBS} nlohmann_json::nlohmann_json ${YAML_CPP_LIBRARIES} PNG::PNG)
  set(POMONA_FUZZ_LINK pomona_fuzz_readers)
else()
  set(POMONA_FUZZ_LINK pomona nlohmann_json::nlohmann_json ${OpenCV_LIBS})
endif()

set(POMONA_FUZZ_READERS
  camera_info capture_json labels masks pairs pfm ply png_rows safetensors synth_params trackplant)

foreach(reader IN LISTS POMONA_FUZZ_READERS)
  add_executable(fuzz_${reader} fuzz_${reader}.cpp fuzz_util.h)
  target_compile_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_${reader} PRIVATE ${POMONA_FUZZ_LINK})
  list(APPEND POMONA_FUZZ_TARGETS fuzz_${reader})
  # One pass over the kept corpus (regression inputs included); any crash, sanitizer report,
  # >5 s input or >1 GiB allocation fails the test. -runs=0 executes the corpus only and
  # writes nothing into it.
  add_test(NAME Fuzz.Replay.${reader}
    COMMAND fuzz_${reader} -runs=0 -timeout=5 -rss_limit_mb=2048 -malloc_limit_mb=1024
            -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/replay-${reader}-
            ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${reader})
  set_tests_properties(Fuzz.Replay.${reader} PROPERTIES TIMEOUT 60 LABELS fuzz
    ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1:abort_on_error=0;UBSAN_OPTIONS=print_stacktrace=1")
endforeach()
add_custom_target(pomona_fuzz_targets DEPENDS ${POMONA_FUZZ_TARGETS})
