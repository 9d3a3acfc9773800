# libFuzzer targets (DLOPLAN_FUZZ=ON, clang): scripts/run_fuzz.sh builds and runs them.
foreach(name task plan simulate observation)
  add_executable(dloplan_fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(dloplan_fuzz_${name} PRIVATE dloplan dloplan_warnings)
  target_compile_options(dloplan_fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(dloplan_fuzz_${name} PRIVATE -fsanitize=fuzzer)
endforeach()
