import numpy as np
import pytest

from coopt_core import BoxDesignSpace, InvalidDesignError
from coopt_core.testing import DesignSpaceContract


def make_box() -> BoxDesignSpace:
    space = BoxDesignSpace(["length", "radius"], [0.5, 0.1], [1.5, 0.3], default=[1.0, 0.2])
    space.name = "box"
    return space


class TestBoxContract(DesignSpaceContract):
    def make_space(self):
        return make_box()

    def invalid_designs(self):
        return [None, [1.0], [1.0, 0.2, 3.0], [2.0, 0.2], [1.0, float("nan")]]


def test_out_of_range_message_names_field_and_range():
    with pytest.raises(InvalidDesignError, match=r"'radius'.*0\.5.*allowed range is \[0\.1, 0\.3\]"):
        make_box().validate([1.0, 0.5])


def test_wrong_length_message():
    with pytest.raises(InvalidDesignError, match="has 2 parameters"):
        make_box().validate([1.0, 0.2, 0.3])


def test_features_scale_to_unit_box():
    space = make_box()
    np.testing.assert_allclose(space.features([0.5, 0.3]), [-1.0, 1.0])
    np.testing.assert_allclose(space.features(space.default()), [0.0, 0.0], atol=1e-7)


def test_json_names_parameters_and_missing_is_error():
    space = make_box()
    assert space.to_json([1.0, 0.2]) == {"length": 1.0, "radius": 0.2}
    with pytest.raises(InvalidDesignError, match="missing"):
        space.from_json({"length": 1.0})


def test_sample_rejects_zero():
    with pytest.raises(InvalidDesignError):
        make_box().sample(0, np.random.default_rng(0))


def test_a_misspelt_parameter_of_a_design_dict_is_named():
    import pytest

    from coopt_core.design_space import BoxDesignSpace
    from coopt_core.errors import InvalidDesignError

    space = BoxDesignSpace(["length", "radius"], [0.0, 0.0], [1.0, 1.0])
    with pytest.raises(InvalidDesignError, match="no parameter 'lenght'. Did you mean 'length'"):
        space.from_json({"lenght": 0.5, "radius": 0.5})
    assert space.from_json({"length": 0.5, "radius": 0.25}).tolist() == [0.5, 0.25]
