# The learning checks of sac_smoke_test.cpp (in the program SIMBA_TEST_TARGET_sac_smoke_test names):
# the Pendulum preset's 20k-step run (about a minute of CPU) and small networks in 5000 steps (25 s).
# DISABLED_ tests, run explicitly with the label "slow" so that the default test command
# (ctest -LE slow) skips them.
if(NOT SIMBA_TEST_TARGET_sac_smoke_test)  # left out by SIMBA_TEST_PROGRAMS
  return()
endif()
add_test(NAME sac_smoke.pendulum_preset
  COMMAND ${SIMBA_TEST_TARGET_sac_smoke_test} --gtest_also_run_disabled_tests
          --gtest_filter=SacSmoke.DISABLED_PendulumPresetReachesMinus200)
set_tests_properties(sac_smoke.pendulum_preset PROPERTIES LABELS slow TIMEOUT 900)
add_test(NAME sac_smoke.small_networks_5000_steps
  COMMAND ${SIMBA_TEST_TARGET_sac_smoke_test} --gtest_also_run_disabled_tests
          --gtest_filter=SacSmoke.DISABLED_PendulumSmallNetworksLearnInFiveThousandSteps)
set_tests_properties(sac_smoke.small_networks_5000_steps PROPERTIES LABELS slow TIMEOUT 900)
