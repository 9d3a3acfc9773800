# libFuzzer targets (DLOPLAN_FUZZ=ON, clang): scripts/run_fuzz.sh builds and runs them.
set(targets task plan simulate observation)
# The camera pipeline (dloplan_perception; OpenCV itself is not instrumented).
if(TARGET dloplan_perception)
  list(APPEND targets observe)
endif()
foreach(name IN LISTS targets)
  add_executable(dloplan_fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(dloplan_fuzz_${name} PRIVATE dloplan dloplan_warnings)
  target_compile_options(dloplan_fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(dloplan_fuzz_${name} PRIVATE -fsanitize=fuzzer)
endforeach()
if(TARGET dloplan_perception)
  target_link_libraries(dloplan_fuzz_observe PRIVATE dloplan_perception)
endif()
# Each target as a ctest test too (label fuzz), so that scripts/run_sanitizers.sh --fuzz-seconds
# can run the fuzzers in the same ctest pool as the suite: the cores that the suite's last shards
# leave idle fuzz instead (CI). Each still gets its whole time ($DLOPLAN_FUZZ_SECONDS, default
# 60). The high COST starts them first, before the shards that fill the gaps.
foreach(name IN LISTS targets)
  add_test(NAME fuzz_${name} COMMAND ${PROJECT_SOURCE_DIR}/scripts/run_fuzz.sh --no-build ${name})
  set_tests_properties(fuzz_${name} PROPERTIES LABELS fuzz COST 1000 TIMEOUT 1200)
endforeach()
