find_package(benchmark REQUIRED)
# Some benchmarks look inside the library (src/common/threads.hpp).
include_directories(${PROJECT_SOURCE_DIR}/src)
add_executable(dloplan_bench_model model_benchmark.cpp)
target_link_libraries(dloplan_bench_model PRIVATE dloplan benchmark::benchmark fmt::fmt dloplan_warnings)

# The benchmark prints how it was built, since numbers mean little without the flags.
string(TOUPPER "${CMAKE_BUILD_TYPE}" _dloplan_build_type)
string(STRIP "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_dloplan_build_type}}" _dloplan_cxx_flags)
get_target_property(_dloplan_library_flags dloplan COMPILE_OPTIONS)
if(NOT _dloplan_library_flags)
  set(_dloplan_library_flags "")
endif()
list(JOIN _dloplan_library_flags " " _dloplan_library_flags)
target_compile_definitions(dloplan_bench_model PRIVATE
  DLOPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DLOPLAN_BUILD_TYPE="${CMAKE_BUILD_TYPE}"
  DLOPLAN_CXX_FLAGS="${_dloplan_cxx_flags}"
  DLOPLAN_LIBRARY_FLAGS="${_dloplan_library_flags}")

add_executable(dloplan_bench_refine refine_benchmark.cpp)
target_link_libraries(dloplan_bench_refine PRIVATE dloplan fmt::fmt dloplan_warnings)
target_compile_definitions(dloplan_bench_refine PRIVATE DLOPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(dloplan_bench_coarse coarse_benchmark.cpp)
target_link_libraries(dloplan_bench_coarse PRIVATE dloplan fmt::fmt dloplan_warnings)
target_compile_definitions(dloplan_bench_coarse PRIVATE DLOPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(dloplan_bench_float_agreement float_agreement.cpp)
target_link_libraries(dloplan_bench_float_agreement PRIVATE dloplan fmt::fmt dloplan_warnings)
target_compile_definitions(dloplan_bench_float_agreement PRIVATE DLOPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(dloplan_bench_regime regime.cpp)
target_link_libraries(dloplan_bench_regime PRIVATE dloplan fmt::fmt dloplan_warnings)

add_executable(dloplan_bench_robustness robustness.cpp)
target_link_libraries(dloplan_bench_robustness PRIVATE dloplan fmt::fmt nlohmann_json::nlohmann_json dloplan_warnings)
target_compile_definitions(dloplan_bench_robustness PRIVATE DLOPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(dloplan_bench_closed_loop closed_loop.cpp)
target_link_libraries(dloplan_bench_closed_loop PRIVATE dloplan dloplan_render fmt::fmt dloplan_warnings)
target_compile_definitions(dloplan_bench_closed_loop PRIVATE DLOPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The "_images" modes: the real rope rendered (tests/support/scene.hpp) and observed by the camera
# pipeline (dloplan_perception defines DLOPLAN_WITH_PERCEPTION).
if(DLOPLAN_PERCEPTION)
  target_link_libraries(dloplan_bench_closed_loop PRIVATE dloplan_perception dloplan_scene)
endif()

add_executable(dloplan_bench_calibration calibration.cpp)
target_link_libraries(dloplan_bench_calibration PRIVATE dloplan fmt::fmt dloplan_warnings)

add_executable(dloplan_bench_floor rest_floor.cpp)
target_link_libraries(dloplan_bench_floor PRIVATE dloplan fmt::fmt dloplan_warnings)
target_compile_definitions(dloplan_bench_floor PRIVATE DLOPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(dloplan_bench_oracle oracle.cpp)
target_link_libraries(dloplan_bench_oracle PRIVATE dloplan fmt::fmt dloplan_warnings)
target_compile_definitions(dloplan_bench_oracle PRIVATE DLOPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The camera pipeline on rendered scenes with known centrelines (docs/perception.md).
if(DLOPLAN_PERCEPTION)
  add_executable(dloplan_bench_perception perception.cpp)
  target_link_libraries(dloplan_bench_perception PRIVATE dloplan dloplan_perception dloplan_scene fmt::fmt
    dloplan_warnings)
endif()
