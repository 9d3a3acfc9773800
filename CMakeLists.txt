cmake_minimum_required(VERSION 3.22)
project(dloplan VERSION 0.2.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(DLOPLAN_WERROR "Treat compiler warnings as errors (CI turns this on)" OFF)
option(DLOPLAN_BUILD_TESTS "Build the GoogleTest suite" ON)
option(DLOPLAN_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(DLOPLAN_PYTHON "Build the Python module into build/python (pybind11, numpy; skipped when absent)" ON)
# plan under mpirun splits its search over the processes (docs/scaling.md). AUTO: when OpenMPI
# (or another MPI) is found; without it everything builds and runs in one process as before.
set(DLOPLAN_MPI AUTO CACHE STRING "Build with MPI for mpirun -n K dloplan plan: AUTO (when found), ON, OFF")
# The camera pipeline (dloplan::perception, `dloplan observe`) needs OpenCV 4 with contrib's ximgproc.
option(DLOPLAN_PERCEPTION "Build dloplan::perception and dloplan observe (OpenCV with ximgproc)" ON)
option(DLOPLAN_FUZZ "Build the libFuzzer targets in fuzz/, everything instrumented (clang only)" OFF)
if(DLOPLAN_FUZZ)
  include(${PROJECT_SOURCE_DIR}/cmake/fuzz.cmake)
endif()
# One instruction set for every target: Eigen's fixed-size types change layout with it, so the
# library, the CLI and the tests must agree. x86-64-v3 (AVX2 + FMA, any x86 CPU since about 2015)
# is the portable default; "native" opts in to everything this CPU has (AVX-512 here), "x86-64"
# runs anywhere. The MPPI rollout kernel picks AVX-512 at run time either way.
set(DLOPLAN_ARCH "x86-64-v3" CACHE STRING "Value of -march for all targets (x86-64, x86-64-v3, native, ...)")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  add_compile_options(-march=${DLOPLAN_ARCH})
endif()

include(GNUInstallDirs)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
set(DLOPLAN_WITH_MPI OFF)
if(DLOPLAN_MPI STREQUAL "AUTO")
  find_package(MPI COMPONENTS CXX)
  set(DLOPLAN_WITH_MPI ${MPI_CXX_FOUND})
elseif(DLOPLAN_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
  set(DLOPLAN_WITH_MPI ON)
endif()
message(STATUS "dloplan: MPI ${DLOPLAN_WITH_MPI} (DLOPLAN_MPI=${DLOPLAN_MPI})")

# Warnings for our own code only; third-party headers come in as SYSTEM.
add_library(dloplan_warnings INTERFACE)
target_compile_options(dloplan_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Woverloaded-virtual
  -Wcast-align -Wdouble-promotion -Wimplicit-fallthrough
  $<$<BOOL:${DLOPLAN_WERROR}>:-Werror>)

# The library: model, control, problem, mppi, refine, planner, io. The CLI, tests and benchmarks
# link it. Pictures and animations (render/, cairo) are a library of their own on top of it, so
# that a program using the planner does not need cairo.
file(GLOB_RECURSE DLOPLAN_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/*.cpp)
list(FILTER DLOPLAN_SOURCES EXCLUDE REGEX "/src/(render|perception)/")
add_library(dloplan STATIC ${DLOPLAN_SOURCES})
add_library(dloplan::dloplan ALIAS dloplan)
target_include_directories(dloplan PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# The library's own headers (src/): not installed, not part of the API. Tests and benchmarks
# that look inside add this too.
target_include_directories(dloplan PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(dloplan
  PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX
  PRIVATE nlohmann_json::nlohmann_json fmt::fmt $<BUILD_INTERFACE:dloplan_warnings>)
# MPI stays inside the library (src/common/process_group.cpp): no MPI header is public, but a
# program linking the static library links MPI too.
if(DLOPLAN_WITH_MPI)
  target_link_libraries(dloplan PRIVATE MPI::MPI_CXX)
  target_compile_definitions(dloplan PRIVATE DLOPLAN_WITH_MPI=1)
else()
  target_compile_definitions(dloplan PRIVATE DLOPLAN_WITH_MPI=0)
endif()
# -fno-math-errno lets sqrt vectorize; we never read errno.
target_compile_options(dloplan PRIVATE -fno-math-errno)
# The Python module is a shared object that links the static libraries: position-independent
# code, without giving up inlining within the library (-fno-semantic-interposition).
if(DLOPLAN_PYTHON)
  set_target_properties(dloplan PROPERTIES POSITION_INDEPENDENT_CODE ON)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(dloplan PRIVATE -fno-semantic-interposition)
  endif()
endif()
# A program built against the installed library must use the same instruction set (above).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  target_compile_options(dloplan INTERFACE $<INSTALL_INTERFACE:-march=${DLOPLAN_ARCH}>)
endif()
# The coarse search's rollout kernel also gets a 512-bit build, picked at run time on CPUs with
# AVX-512 (src/mppi/batch_rollout.cpp); everything else stays at DLOPLAN_ARCH.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  # gcc's scheduler flags; clang (DLOPLAN_FUZZ) has no -fsched-pressure.
  set(DLOPLAN_SCHEDULE_FLAGS "")
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    set(DLOPLAN_SCHEDULE_FLAGS "-fschedule-insns;-fsched-pressure")
  endif()
  set_source_files_properties(${PROJECT_SOURCE_DIR}/src/mppi/kernel_avx512.cpp PROPERTIES
    COMPILE_OPTIONS "-march=x86-64-v4;-mprefer-vector-width=512;${DLOPLAN_SCHEDULE_FLAGS}")
  set_source_files_properties(${PROJECT_SOURCE_DIR}/src/mppi/kernel_portable.cpp PROPERTIES
    COMPILE_OPTIONS "${DLOPLAN_SCHEDULE_FLAGS}")
endif()
target_compile_definitions(dloplan PUBLIC DLOPLAN_VERSION="${PROJECT_VERSION}")

file(GLOB DLOPLAN_RENDER_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/render/*.cpp)
# The animation's page and app are HTML and JavaScript files, embedded as strings at build time.
set(DLOPLAN_EMBEDDED_TEXTS)
foreach(text IN ITEMS "kAnimationPage;animation_page.html" "kAnimationApp;animation_app.js")
  list(GET text 0 name)
  list(GET text 1 file)
  set(output ${CMAKE_CURRENT_BINARY_DIR}/generated/render/${file}.inc)
  add_custom_command(OUTPUT ${output}
    COMMAND ${CMAKE_COMMAND} -DINPUT=${PROJECT_SOURCE_DIR}/src/render/${file} -DNAME=${name}
      -DOUTPUT=${output} -P ${PROJECT_SOURCE_DIR}/cmake/embed_text.cmake
    DEPENDS ${PROJECT_SOURCE_DIR}/src/render/${file} ${PROJECT_SOURCE_DIR}/cmake/embed_text.cmake
    COMMENT "Embedding src/render/${file}" VERBATIM)
  list(APPEND DLOPLAN_EMBEDDED_TEXTS ${output})
endforeach()
add_library(dloplan_render STATIC ${DLOPLAN_RENDER_SOURCES} ${DLOPLAN_EMBEDDED_TEXTS})
target_include_directories(dloplan_render PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
add_library(dloplan::render ALIAS dloplan_render)
set_target_properties(dloplan_render PROPERTIES EXPORT_NAME render)
target_link_libraries(dloplan_render
  PUBLIC dloplan
  PRIVATE nlohmann_json::nlohmann_json fmt::fmt PkgConfig::CAIRO $<BUILD_INTERFACE:dloplan_warnings>)

if(DLOPLAN_PYTHON)
  set_target_properties(dloplan_render PROPERTIES POSITION_INDEPENDENT_CODE ON)
endif()

# The camera: a frame to the rope's polyline (src/perception, OpenCV). A library of its own on top
# of dloplan, so that a program that only plans does not need OpenCV; no OpenCV type is public.
if(DLOPLAN_PERCEPTION)
  find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d ximgproc)
  file(GLOB DLOPLAN_PERCEPTION_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/perception/*.cpp)
  add_library(dloplan_perception STATIC ${DLOPLAN_PERCEPTION_SOURCES})
  add_library(dloplan::perception ALIAS dloplan_perception)
  set_target_properties(dloplan_perception PROPERTIES EXPORT_NAME perception)
  # src/: the strict JSON reader of the io layer.
  target_include_directories(dloplan_perception PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_include_directories(dloplan_perception SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(dloplan_perception
    PUBLIC dloplan
    PRIVATE nlohmann_json::nlohmann_json fmt::fmt ${OpenCV_LIBS} $<BUILD_INTERFACE:dloplan_warnings>)
  target_compile_definitions(dloplan_perception PUBLIC DLOPLAN_WITH_PERCEPTION=1)
  if(DLOPLAN_PYTHON)
    set_target_properties(dloplan_perception PROPERTIES POSITION_INDEPENDENT_CODE ON)
  endif()
  # Synthetic camera frames with known centrelines, for the tests and benchmarks only.
  if(DLOPLAN_BUILD_TESTS OR DLOPLAN_BUILD_BENCHMARKS)
    add_library(dloplan_scene STATIC ${PROJECT_SOURCE_DIR}/tests/support/scene.cpp)
    target_include_directories(dloplan_scene PUBLIC ${PROJECT_SOURCE_DIR}/tests)
    target_include_directories(dloplan_scene SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
    target_link_libraries(dloplan_scene PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json ${OpenCV_LIBS}
      PRIVATE dloplan_warnings)
  endif()
endif()

add_executable(dloplan_cli cli/main.cpp cli/reporting.cpp cli/planner_output.cpp cli/plan.cpp cli/replan.cpp
  cli/simulate.cpp cli/evaluate.cpp cli/calibrate.cpp cli/export.cpp cli/render.cpp)
# One file per command, compiled as one unit: each includes most of the library's headers, and
# ten units cost 70 s of CPU against about 25 s.
set_target_properties(dloplan_cli PROPERTIES OUTPUT_NAME dloplan UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
target_link_libraries(dloplan_cli PRIVATE dloplan dloplan_render CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json
  dloplan_warnings)
# `dloplan observe` is an executable of its own, run by dloplan: the planner's process does not
# load OpenCV (its libraries would add about 150 shared objects and their memory to every command).
if(DLOPLAN_PERCEPTION)
  add_executable(dloplan_observe_cli cli/observe_main.cpp)
  set_target_properties(dloplan_observe_cli PROPERTIES OUTPUT_NAME dloplan-observe)
  target_link_libraries(dloplan_observe_cli PRIVATE dloplan dloplan_perception CLI11::CLI11 fmt::fmt dloplan_warnings)
  add_dependencies(dloplan_cli dloplan_observe_cli)
endif()

# cmake --install: the CLI, both libraries, the headers and a CMake package, so that a program
# finds them with find_package(dloplan) and links dloplan::dloplan (and dloplan::render).
include(CMakePackageConfigHelpers)
set(DLOPLAN_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/dloplan)
set(DLOPLAN_INSTALLED_LIBRARIES dloplan dloplan_render)
if(DLOPLAN_PERCEPTION)
  list(APPEND DLOPLAN_INSTALLED_LIBRARIES dloplan_perception)
endif()
install(TARGETS ${DLOPLAN_INSTALLED_LIBRARIES} EXPORT dloplanTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS dloplan_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
if(DLOPLAN_PERCEPTION)
  install(TARGETS dloplan_observe_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/dloplan DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT dloplanTargets NAMESPACE dloplan:: DESTINATION ${DLOPLAN_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/dloplanConfig.cmake.in
  ${PROJECT_BINARY_DIR}/dloplanConfig.cmake INSTALL_DESTINATION ${DLOPLAN_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/dloplanConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/dloplanConfig.cmake ${PROJECT_BINARY_DIR}/dloplanConfigVersion.cmake
  DESTINATION ${DLOPLAN_CMAKE_DIR})

set(DLOPLAN_PYTHON_MODULE OFF)
if(DLOPLAN_PYTHON)
  add_subdirectory(python)
endif()

if(DLOPLAN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  # The render tests decode the pictures with cairo.
  target_link_libraries(dloplan_test_cases PUBLIC dloplan_render PkgConfig::CAIRO)
  if(DLOPLAN_PERCEPTION)
    target_link_libraries(dloplan_test_cases PUBLIC dloplan_perception dloplan_scene)
  endif()
endif()
if(DLOPLAN_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(DLOPLAN_FUZZ)
  add_subdirectory(fuzz)
endif()
