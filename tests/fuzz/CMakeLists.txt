# The libFuzzer target over the checkpoint readers and its seed generator (SIMBA_BUILD_FUZZERS).
# Run both with tests/fuzz/run.sh SECONDS.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "SIMBA_BUILD_FUZZERS needs clang for libFuzzer "
                      "(configure with -DCMAKE_CXX_COMPILER=clang++-14, or use tests/fuzz/run.sh)")
endif()

set(simba_fuzz_flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
                     -fno-omit-frame-pointer)
add_executable(checkpoint_fuzz checkpoint_fuzz.cpp)
target_link_libraries(checkpoint_fuzz PRIVATE simba_project_options)
target_compile_options(checkpoint_fuzz PRIVATE ${simba_fuzz_flags})
target_link_options(checkpoint_fuzz PRIVATE ${simba_fuzz_flags})

add_executable(checkpoint_fuzz_seeds make_seeds.cpp)
target_link_libraries(checkpoint_fuzz_seeds PRIVATE simba_project_options)
