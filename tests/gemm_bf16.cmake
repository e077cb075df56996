# simba::gemm::set_bf16's refusal on a CPU without bf16, checked on any CPU: DNNL_MAX_CPU_ISA
# hides AVX512_BF16 and AMX from oneDNN, so set_bf16(true) must return false and say why
# (GemmBf16.SwitchSaysWhetherItIsInEffect compares with oneDNN's effective ISA and prints the
# reason). oneDNN builds only: elsewhere the reason is the missing SIMBA_USE_ONEDNN.
if(NOT SIMBA_USE_ONEDNN OR NOT SIMBA_TEST_TARGET_gemm_bf16_test)
  return()
endif()
add_test(NAME GemmBf16.RefusedWhenOneDnnSeesNoBf16
  COMMAND ${SIMBA_TEST_TARGET_gemm_bf16_test} --gtest_filter=GemmBf16.SwitchSaysWhetherItIsInEffect)
set_tests_properties(GemmBf16.RefusedWhenOneDnnSeesNoBf16 PROPERTIES
  ENVIRONMENT DNNL_MAX_CPU_ISA=AVX512_CORE LABELS unit
  PASS_REGULAR_EXPRESSION "bf16 unavailable: oneDNN finds no AVX512_BF16 or AMX"
  FAIL_REGULAR_EXPRESSION "FAILED")
