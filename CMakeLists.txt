cmake_minimum_required(VERSION 3.20)
project(Pomona VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

option(POMONA_FUZZ "Build libFuzzer targets for every reader (clang; ASan+UBSan)" OFF)
if(POMONA_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
  return()
endif()
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(POMONA_BUILD_TESTS "Build the GoogleTest suite" ON)
option(POMONA_BUILD_BENCH "Build the Google Benchmark suite" ON)
option(POMONA_BUILD_PYTHON "Build the Python module (pybind11) where pybind11 is found" ON)
# The native CPU backend (kernels/*/*_native.cpp, kernels/cpu/) is vectorised for this instruction set; the whole build
# uses it so that Eigen's templates are compiled one way only. x86-64-v3 = AVX2 + FMA (every
# x86 server and laptop since ~2015); "native" adds AVX-512 where the build machine has it.
# fp-contract off keeps the plain references and the orchard generator bit-identical to before.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set(POMONA_CPU_ARCH "x86-64-v3" CACHE STRING "-march for the build (empty: compiler default)")
else()
  set(POMONA_CPU_ARCH "" CACHE STRING "-march for the build (empty: compiler default)")
endif()
if(POMONA_CPU_ARCH)
  add_compile_options(-march=${POMONA_CPU_ARCH})
endif()
add_compile_options(-ffp-contract=off)
# AddressSanitizer + UndefinedBehaviorSanitizer over the library, CLI and tests (CI builds it in
# build-asan and runs the readers and the light pipeline tests under it; see .ci/run).
option(POMONA_SANITIZE "Build with -fsanitize=address,undefined" OFF)
if(POMONA_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

include(GNUInstallDirs)
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

find_package(Vulkan REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d features2d ximgproc)
# What libpomona and the CLI link: not imgcodecs, whose ~140 libraries would cost every process
# 0.1 s to load (PNG and JPEG go through libpng and libjpeg, pipeline/capture/image_file.h).
# Tests and benches link ${OpenCV_LIBS}, imgcodecs included, as the peer they compare with.
set(POMONA_OPENCV_LIBS opencv_core opencv_imgproc opencv_calib3d opencv_features2d)
find_package(Threads REQUIRED)
find_package(yaml-cpp REQUIRED)  # ROS camera_info files (pipeline/capture/camera_info_ros.cpp)
find_package(SQLite3 REQUIRED)  # the season store (pipeline/track/store.cpp)
find_package(PNG REQUIRED)  # a PNG's first rows only, and PNG output (pipeline/capture/png_rows.cpp, image_file.cpp)
find_package(JPEG REQUIRED)  # JPEG input and thumbnails (pipeline/capture/image_file.cpp)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate)  # whole-buffer inflate of capture PNGs (png_rows.cpp)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

# --- shaders: every shaders/**/*.comp becomes SPIR-V embedded in the library ---
include(EmbedShaders)
pomona_embed_shaders(POMONA_SHADER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/shaders)

# --- the lean engine core (Pomona::core): runtime, kernels (both backends), the weights reader
# and the matcher's modules. Its only shared-library dependencies are the Vulkan loader and the
# C/C++ runtime (Eigen and nlohmann are header-only; OpenBLAS is loaded at run time when
# present, kernels/cpu/sgemm.cpp), so it travels to a bare GPU machine (tools/gpu-check.sh) and
# a robot links it to run the matcher on clouds it already has.
file(GLOB_RECURSE POMONA_CORE_SOURCES CONFIGURE_DEPENDS runtime/*.cpp kernels/*.cpp pipeline/matcher/*.cpp)
list(APPEND POMONA_CORE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/assoc/hungarian.cpp)
add_library(pomona_core SHARED ${POMONA_CORE_SOURCES} ${POMONA_SHADER_SOURCES})
set_target_properties(pomona_core PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  EXPORT_NAME core)
add_library(Pomona::core ALIAS pomona_core)
# <pomona/...> (include/pomona: the public API) and, beneath it, the project headers it reaches.
target_include_directories(pomona_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}> $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(pomona_core PUBLIC Vulkan::Vulkan Eigen3::Eigen
  PRIVATE nlohmann_json::nlohmann_json Threads::Threads ${CMAKE_DL_LIBS})
target_compile_definitions(pomona_core PUBLIC POMONA_VERSION="${PROJECT_VERSION}")
# The core's Eigen objects stay inside it (its version script exports pomona:: only), so its
# alignment is its own; the pipeline library below shares Eigen objects with PCL and OpenCV.
target_compile_definitions(pomona_core PRIVATE EIGEN_MAX_ALIGN_BYTES=16)
target_compile_options(pomona_core PRIVATE -Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers)
target_link_options(pomona_core PRIVATE "LINKER:--version-script=${CMAKE_CURRENT_SOURCE_DIR}/cmake/pomona.map")
set_property(TARGET pomona_core APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmake/pomona.map)

# Binaries find the models at run time in share/pomona/models beside their own folder
# (pipeline/matcher/model_path.h): the build tree gets that folder as a link to models/.
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/share/pomona)
file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/models ${CMAKE_BINARY_DIR}/share/pomona/models SYMBOLIC)

# --- the pipeline library (Pomona::pomona): captures, stereo, clouds, association methods,
# tracking, growth and file formats over the core, with OpenCV, PCL, AprilTag, SQLite, yaml-cpp.
file(GLOB_RECURSE POMONA_SOURCES CONFIGURE_DEPENDS pipeline/*.cpp)
list(FILTER POMONA_SOURCES EXCLUDE REGEX "/pipeline/matcher/")
list(REMOVE_ITEM POMONA_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/assoc/hungarian.cpp)
# Translation units that need PCL are named *_pcl.cpp and built in their own target,
# so PCL's heavy headers reach only them.
list(FILTER POMONA_SOURCES EXCLUDE REGEX "_pcl\\.cpp$")
file(GLOB_RECURSE POMONA_PCL_SOURCES CONFIGURE_DEPENDS pipeline/*_pcl.cpp)

# Shared, so that consumers of the installed package need only its public dependencies.
add_library(pomona SHARED ${POMONA_SOURCES})
set_target_properties(pomona PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
add_library(Pomona::pomona ALIAS pomona)
# Eigen's alignment must be one value in every translation unit and library that shares Eigen
# objects or frees Eigen memory: Debian's PCL (and OpenCV) are built for baseline x86-64, where
# it is 16 bytes; under -march=x86-64-v3 Eigen would use 32, and structs holding fixed-size
# matrices (ICP's Matrix4f) or memory freed across the libraries would disagree (wrong fields,
# double frees). So for everything built here (the CLI, tests, benches, the Python module) it is
# 16; the installed headers hold no fixed-size vectorisable Eigen member (Vector3f only) and no
# Eigen heap object, so a consumer of the package keeps its own. (It caps the static alignment
# only: heap blocks stay 32-byte aligned under AVX, 16 under SSE; see libpomona_pcl.)
target_compile_definitions(pomona PUBLIC $<BUILD_INTERFACE:EIGEN_MAX_ALIGN_BYTES=16>)
target_link_libraries(pomona
  PUBLIC pomona_core
  PUBLIC ${POMONA_OPENCV_LIBS}
  PRIVATE nlohmann_json::nlohmann_json Threads::Threads ${YAML_CPP_LIBRARIES} SQLite::SQLite3 PNG::PNG JPEG::JPEG
    PkgConfig::LIBDEFLATE)
target_include_directories(pomona PUBLIC ${OpenCV_INCLUDE_DIRS})
target_compile_options(pomona PRIVATE -Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers)

find_package(apriltag QUIET)
if(apriltag_FOUND)
  # Debian splits the image helpers (image_u8_*) into apriltag-utils.
  target_link_libraries(pomona PRIVATE apriltag::apriltag apriltag::apriltag-utils)
else()
  find_library(APRILTAG_LIB apriltag REQUIRED)
  find_path(APRILTAG_INC apriltag/apriltag.h REQUIRED)
  target_link_libraries(pomona PRIVATE ${APRILTAG_LIB})
  target_include_directories(pomona PRIVATE ${APRILTAG_INC} ${APRILTAG_INC}/apriltag)
endif()

if(POMONA_PCL_SOURCES)
  # PCL's code is its own shared library (libpomona_pcl, hidden visibility but for its API in
  # pipeline/baselines/icp_align_pcl.h): it is compiled for the baseline x86-64 libpcl was
  # built with (PCL's headers take other paths under __AVX__, and pcl::VoxelGrid double-frees
  # when compiled for x86-64-v3), where Eigen's heap alignment is 16 (plain malloc) against
  # libpomona's 32 under AVX (Eigen's own aligned_malloc); inside libpomona the linker would
  # keep one copy of each Eigen inline function for both (a bad free in a clang -O1 build).
  find_package(PCL REQUIRED COMPONENTS common filters kdtree search registration)
  add_library(pomona_pcl SHARED ${POMONA_PCL_SOURCES})
  set_target_properties(pomona_pcl PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  target_include_directories(pomona_pcl PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PCL_INCLUDE_DIRS})
  target_link_libraries(pomona_pcl PRIVATE ${PCL_LIBRARIES})
  target_compile_definitions(pomona_pcl PRIVATE ${PCL_DEFINITIONS} EIGEN_MAX_ALIGN_BYTES=16)
  if(POMONA_CPU_ARCH AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
    set(POMONA_PCL_ARCH -march=x86-64)
    target_compile_options(pomona_pcl PRIVATE ${POMONA_PCL_ARCH})
  endif()
  target_link_libraries(pomona PRIVATE pomona_pcl)
  set(POMONA_LIBRARIES pomona_core pomona pomona_pcl)
else()
  set(POMONA_LIBRARIES pomona_core pomona)
endif()
# libpomona exports its own API only, so that a program built for another instruction set
# (or the PCL tests, built for PCL's) cannot interpose its Eigen inline functions.
target_link_options(pomona PRIVATE "LINKER:--version-script=${CMAKE_CURRENT_SOURCE_DIR}/cmake/pomona.map")
set_property(TARGET pomona APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmake/pomona.map)

# What the core sees on a machine (devices, validation layer, native GEMMs), linking the core only.
add_executable(pomona_core_info tools/core_info/main.cpp)
set_target_properties(pomona_core_info PROPERTIES OUTPUT_NAME pomona-core-info)
target_link_libraries(pomona_core_info PRIVATE pomona_core nlohmann_json::nlohmann_json)

# --- the CLI ---
file(GLOB POMONA_CLI_SOURCES CONFIGURE_DEPENDS tools/pomona/*.cpp)
add_executable(pomona_cli ${POMONA_CLI_SOURCES})
set_target_properties(pomona_cli PROPERTIES OUTPUT_NAME pomona)
target_link_libraries(pomona_cli PRIVATE pomona nlohmann_json::nlohmann_json ${POMONA_OPENCV_LIBS})
target_include_directories(pomona_cli PRIVATE ${OpenCV_INCLUDE_DIRS})

# --- the Python module `pomona` (tools/python): import pomona, numpy arrays in and out ---
# Installed under POMONA_PYTHON_DIR (Debian's system site: lib/python3/dist-packages), finding
# libpomona by a path relative to itself.
if(POMONA_BUILD_PYTHON)
  # The system's Python (its numpy and pytest), not one earlier on PATH.
  if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG QUIET)
endif()
if(POMONA_BUILD_PYTHON AND pybind11_FOUND)
  set(POMONA_PYTHON_DIR "lib/python3/dist-packages" CACHE STRING "where the Python package is installed, under the prefix")
  pybind11_add_module(pomona_python MODULE tools/python/pomona_module.cpp)
  file(RELATIVE_PATH POMONA_PY_TO_LIB "/p/${POMONA_PYTHON_DIR}/pomona" "/p/${CMAKE_INSTALL_LIBDIR}")
  set_target_properties(pomona_python PROPERTIES OUTPUT_NAME _pomona
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/pomona
    INSTALL_RPATH "$ORIGIN/${POMONA_PY_TO_LIB}")
  target_link_libraries(pomona_python PRIVATE pomona nlohmann_json::nlohmann_json)
  configure_file(tools/python/pomona/__init__.py ${CMAKE_BINARY_DIR}/python/pomona/__init__.py COPYONLY)
  install(TARGETS pomona_python LIBRARY DESTINATION ${POMONA_PYTHON_DIR}/pomona)
  install(FILES tools/python/pomona/__init__.py DESTINATION ${POMONA_PYTHON_DIR}/pomona)
endif()

if(POMONA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  # The clang sanitizer build also builds the fuzz targets, to replay their corpora (CI).
  if(POMONA_SANITIZE AND CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    add_subdirectory(tests/fuzz)
  endif()
endif()
if(POMONA_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# --- install + package config so other projects can find_package(Pomona) ---
install(TARGETS ${POMONA_LIBRARIES} pomona_cli pomona_core_info EXPORT PomonaTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The public headers (include/pomona) are the only ones installed: they include nothing but each
# other, the C++ library, Eigen and OpenCV (tests/install/check.sh compiles each on its own).
install(DIRECTORY include/pomona DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
# Every file of models/: the models, their golden files and pomona_shape_encoder.safetensors,
# which the models that name it in `shape_encoder_file` load from beside themselves
# (tests/install/check.sh loads the installed pomona_assoc).
install(DIRECTORY models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/pomona/models OPTIONAL)
install(EXPORT PomonaTargets NAMESPACE Pomona:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/Pomona)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/PomonaConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/PomonaConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/Pomona)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/PomonaConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/PomonaConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/PomonaConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/Pomona)
