# The Pendulum preset's learning check (about a minute of CPU): the DISABLED_ test of
# sac_smoke_test.cpp (in the program SIMBA_TEST_TARGET_sac_smoke_test names), run explicitly with
# the label "slow" so that the default test command (ctest -LE slow) skips it.
if(NOT SIMBA_TEST_TARGET_sac_smoke_test)  # left out by SIMBA_TEST_PROGRAMS
  return()
endif()
add_test(NAME sac_smoke.pendulum_preset
  COMMAND ${SIMBA_TEST_TARGET_sac_smoke_test} --gtest_also_run_disabled_tests
          --gtest_filter=SacSmoke.DISABLED_PendulumPresetReachesMinus200)
set_tests_properties(sac_smoke.pendulum_preset PROPERTIES LABELS slow TIMEOUT 900)
