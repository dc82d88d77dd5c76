"""The toy plugin project's own accuracy gate, through the pytest fixture sphbench installs."""


def test_the_toy_solver_holds_still_water(sphbench_case):
    sphbench_case("still_water", solver="toy").assert_gates()


def test_a_wrong_bound_fails(sphbench_case):
    import pytest

    run = sphbench_case("still_water", solver="toy", overrides=["gates.probe_pressure_error.max=-1"])
    with pytest.raises(pytest.fail.Exception):
        run.assert_gates()
