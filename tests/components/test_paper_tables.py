"""The parameter file against the paper's tables, their numbers typed here on their own.

A digit mistyped in components/data/parameters.toml (K = 653 for 635, a gain's sign) changes every
result of the model and every committed figure with it, so nothing downstream can see it. These
numbers are copied from the paper's Tables 2, 3, 4, 5 and 7, not from the file.
"""

import pytest

from quadcosim.components.parameters import load_parameters

#: Table 2 (SI units; the paper prints some units wrongly, docs/model.md, not their numbers).
TABLE_2 = {
    "l": 0.232,
    "b": 3.13e-5,
    "d": 7.5e-7,
    "m": 0.52,
    "Ix": 6.228e-3,
    "Iy": 6.228e-3,
    "Iz": 1.121e-2,
    "Jr": 6e-5,
    "t_ad": 0.5,
    "r_ad": 0.02,
}
#: Table 3: the supply voltage [V].
TABLE_3_V_MAX = 12.0
#: Table 4: the seven operating speeds [rpm].
TABLE_4 = (1895.0, 1900.0, 1905.0, 1910.0, 1915.0, 1920.0, 2090.0)
#: Table 5: G(s) = K / (s + a) about each operating point, in the order of Table 4: (K, a).
TABLE_5 = (
    (625.0, 19.02),
    (625.0, 19.1),
    (635.0, 19.12),
    (639.0, 19.2),
    (649.0, 19.21),
    (660.0, 19.24),
    (670.0, 19.3),
)
#: Table 7: the PD gains (per degree).
TABLE_7 = {"Kp1": 0.4, "Kd1": 0.055, "Kp2": 0.25, "Kd2": 0.06, "Kp3": -4.0, "Kd3": -2.0}


@pytest.fixture(scope="module")
def file_params():
    return load_parameters()


@pytest.mark.parametrize("name", sorted(TABLE_2))
def test_table_2(file_params, name):
    assert getattr(file_params, name) == TABLE_2[name]


def test_table_3(file_params):
    assert file_params.V_max == TABLE_3_V_MAX


def test_tables_4_and_5_in_the_order_of_table_4(file_params):
    assert tuple(model.rpm for model in file_params.models) == TABLE_4
    assert tuple((model.K, model.a) for model in file_params.models) == TABLE_5


@pytest.mark.parametrize("name", sorted(TABLE_7))
def test_table_7(file_params, name):
    assert getattr(file_params, name) == TABLE_7[name]
