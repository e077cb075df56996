# The libFuzzer targets (SIMBA_BUILD_FUZZERS): the checkpoint readers, and the safetensors reader
# with the named-tensor loader; each with its seed generator.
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

# The safetensors reader and the named-tensor loader, and their seeds.
add_executable(safetensors_fuzz safetensors_fuzz.cpp)
target_link_libraries(safetensors_fuzz PRIVATE simba_project_options)
target_compile_options(safetensors_fuzz PRIVATE ${simba_fuzz_flags})
target_link_options(safetensors_fuzz PRIVATE ${simba_fuzz_flags})

add_executable(safetensors_fuzz_seeds make_safetensors_seeds.cpp)
target_link_libraries(safetensors_fuzz_seeds PRIVATE simba_project_options)
