"""Foundation: errors, registries and boundary checks."""

import numpy as np
import pytest

from torchbuffet import _checks
from torchbuffet._registry import Registry
from torchbuffet.errors import (
    AeroelasticInstabilityError,
    ConfigurationError,
    ShapeError,
    UnknownNameError,
    expected_given,
)


def test_given_registry_when_unknown_name_then_error_lists_valid_names():
    reg = Registry("test spectrum")

    @reg.register("alpha", "a")
    def alpha():
        return 1

    assert reg.resolve("ALPHA") is alpha
    assert reg.resolve("a") is alpha
    user = lambda: 2  # noqa: E731
    assert reg.resolve(user) is user
    with pytest.raises(UnknownNameError, match="'a', 'alpha'") as info:
        reg.resolve("beta")
    assert isinstance(info.value, ValueError)
    with pytest.raises(UnknownNameError):
        reg.resolve(3.0)


def test_given_bad_values_when_checked_then_message_says_expected_and_given():
    with pytest.raises(ConfigurationError, match=r"z0 \[m\]: expected a finite value > 0, got -1"):
        _checks.positive("z0 [m]", -1)
    with pytest.raises(ConfigurationError):
        _checks.positive("U [m/s]", float("nan"))
    with pytest.raises(ConfigurationError):
        _checks.positive_int("order", 2.5)
    with pytest.raises(ShapeError, match=r"expected shape \(3, \*\), got \(2, 2\)"):
        _checks.check_shape("m", np.zeros((2, 2)), (3, None))
    with pytest.raises(ConfigurationError, match="unknown option"):
        _checks.reject_unknown("solver", {"bogus": 1}, ["dt"])
    assert "array of shape (4, 5)" in expected_given("x", "y", np.zeros((4, 5)))


def test_instability_error_carries_speed_and_time():
    err = AeroelasticInstabilityError("diverged", U=80.0, time=12.5, critical_speed=75.0)
    assert isinstance(err, RuntimeError)
    assert (err.U, err.time, err.critical_speed) == (80.0, 12.5, 75.0)


def test_expected_given_accepts_numpy_scalar_types():
    assert "int32" in expected_given("dtype", "a floating dtype", np.int32)


def test_registry_build_turns_unknown_options_into_configuration_errors():
    reg = Registry("test model")

    @reg.register("area")
    def area(a, b=1.0):
        if a < 0:
            raise TypeError("negative side")  # an error of the callable itself
        return a * b

    assert reg.build("area", 2.0, b=3.0) == 6.0
    with pytest.raises(ConfigurationError, match=r"test model 'area'.*colour"):
        reg.build("area", 2.0, colour="red")
    with pytest.raises(TypeError, match="negative side"):
        reg.build("area", -1.0)
