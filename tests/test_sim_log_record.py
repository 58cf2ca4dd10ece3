"""The runner's per-sample record (vfix.sim._kernels.log_row_dtype / record_row): every field
written by name reads back by name as its input, and the run log's arrays are those fields."""

from __future__ import annotations

import numpy as np
import pytest

from vfix.errors import ConfigurationError
from vfix.sim import _kernels
from vfix.sim.log import SimLog

# the record's fields and the shape of one sample of each, for n joints
SHAPES = {
    "t": lambda n: (),
    "q": lambda n: (n,),
    "dq": lambda n: (n,),
    "p_tcp": lambda n: (3,),
    "R_tcp": lambda n: (3, 3),
    "v_tcp": lambda n: (3,),
    "omega_tcp": lambda n: (3,),
    "wrench_true": lambda n: (6,),
    "wrench_meas": lambda n: (6,),
    "wrench_sensor": lambda n: (6,),
    "command": lambda n: (n,),
}


@pytest.mark.parametrize("nj", [6, 7])
def test_record_fields_are_named_and_shaped_for_n_joints(nj: int) -> None:
    dtype = _kernels.log_row_dtype(nj)
    assert dtype.names == tuple(SHAPES)
    for name, shape in SHAPES.items():
        base, sub = dtype.fields[name][0].base, dtype.fields[name][0].shape
        assert base == np.float64 and sub == shape(nj), name
    # packed float64: no padding between the fields
    assert dtype.itemsize == 8 * (1 + 3 * nj + 36)


def test_every_record_field_is_an_array_of_the_log() -> None:
    # the runner builds SimLog(**{field: rows[field]}): every field must be a log array
    fields = set(SimLog.__dataclass_fields__)
    assert set(SHAPES) <= fields


@pytest.mark.parametrize("nj", [6, 7])
def test_record_row_round_trips_every_field(nj: int) -> None:
    rng = np.random.default_rng(nj)
    n = 4
    log = np.zeros(n, dtype=_kernels.log_row_dtype(nj))
    inputs = {name: rng.normal(size=shape(nj)) for name, shape in SHAPES.items()}
    inputs["t"] = 0.125
    k = 2
    R = inputs["R_tcp"].copy()
    R.flags.writeable = False  # the plant's truth is read-only
    ok = _kernels.record_row(
        log, k, inputs["t"], inputs["q"], inputs["dq"], inputs["p_tcp"], R,
        inputs["v_tcp"], inputs["omega_tcp"], inputs["wrench_true"], inputs["wrench_meas"],
        inputs["wrench_sensor"], inputs["command"],
    )  # fmt: skip
    assert ok
    for name, value in inputs.items():
        np.testing.assert_array_equal(log[k][name], value, err_msg=name)
        np.testing.assert_array_equal(log[name][k], value, err_msg=name)
    # the other samples are untouched
    for j in set(range(n)) - {k}:
        for name in SHAPES:
            assert not np.any(log[j][name]), (j, name)


def test_record_row_flags_a_non_finite_command_and_still_writes_it() -> None:
    nj = 6
    log = np.zeros(1, dtype=_kernels.log_row_dtype(nj))
    z3, z6 = np.zeros(3), np.zeros(6)
    cmd = np.zeros(nj)
    cmd[3] = np.nan
    ok = _kernels.record_row(
        log, 0, 0.0, np.ones(nj), np.ones(nj), z3, np.eye(3), z3, z3, z6, z6, z6, cmd
    )
    assert not ok
    assert np.isnan(log[0]["command"][3]) and np.all(log[0]["q"] == 1.0)


@pytest.mark.parametrize("nj", [0, -1])
def test_log_row_dtype_rejects_no_joints(nj: int) -> None:
    with pytest.raises(ConfigurationError, match=str(nj)):
        _kernels.log_row_dtype(nj)
