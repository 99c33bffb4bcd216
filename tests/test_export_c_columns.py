"""A column ``a[:, j]`` of a 2-D table in a translated kernel: the strided view NumPy gives, read and written.

A multivariable law of the user's own (:mod:`hosmc.controllers.multivariable`) hands columns of its info
table to helpers: one scales a column in place (a write through the view), one sums another given by a negative
index. The C export passes the pointer ``info + j`` with the row length as its stride; the run on the arm
equals the joint loop's bit for bit. Another slice of a 2-D table is refused naming the file and the line.
"""

from __future__ import annotations

import importlib.util
import shutil
import sys

import numpy as np
import pytest
from test_export_c_vector import ARM, ARM_RUN, Ts, replay

import hosmc
from hosmc.export import CVectorController, ExportError, generate_sources
from hosmc.realism import Actuator

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc)")

_LAW = """
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from hosmc import _jit
from hosmc.controllers.multivariable import MultivariableLaw


@_jit.njit(inline="always")
def scale_column(v, a):
    for i in range(v.shape[0]):
        v[i] = a * v[i]


@_jit.njit(inline="always")
def column_sum(v):
    acc = 0.0
    for i in range(v.shape[0]):
        acc += v[i]
    return acc


def col_step(cp, state, t, dt, q, q_dot, R, F_n, w_prev, w, info):
    n = q.shape[0]
    for i in range(n):
        info[i, 0] = q_dot[i] - R[i, 1] + cp[i, 0] * (q[i] - R[i, 0])
        info[i, 1] = w_prev[i]
    scale_column(info[:, 1], 0.5)
    total = column_sum(info[:, -2])
    for i in range(n):
        w[i] = R[i, 2] - F_n[i] - cp[0, 1] * info[i, 0] - 0.1 * total + info[i, 1] * 0.01
    return 0.0


@dataclass(frozen=True)
class ColumnLaw(MultivariableLaw):
    NAME: ClassVar[str] = "test_column_law"
    LABEL: ClassVar[str] = "column law"
    JOINT: ClassVar[tuple] = ("K",)
    STATE_NAMES: ClassVar[tuple] = ()
    INFO_NAMES: ClassVar[tuple] = ("s", "half_w_prev")
    mv_kernel = staticmethod(col_step)
    lam: float = 5.0
    K: float = 20.0

    def initial_state(self):
        return np.zeros(0)
"""


def _law_module(tmp_path, text: str = _LAW, name: str = "column_law"):
    path = tmp_path / f"{name}.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # the dataclass machinery looks its module up
    spec.loader.exec_module(mod)
    return mod


def test_columns_of_a_2d_table_read_and_written_bit_identical(tmp_path) -> None:
    law = _law_module(tmp_path).ColumnLaw()
    res = hosmc.simulate(ARM, law, actuator=[Actuator(u_max=10.0), Actuator(u_max=3.0)], **ARM_RUN)
    assert res.ok, res.status_line()
    assert np.any(res["u"] != res["u_limited"])  # w_prev is (G_n u_prev)_i, halved in place by the helper
    # the write through the view reached the table: the signal is half the previous control in channel coordinates
    assert np.any(res["ctrl.half_w_prev"] != 0.0)
    cc = CVectorController(law, Ts, plant=ARM, workdir=tmp_path / "out")
    src = (tmp_path / "out" / "test_column_law.c").read_text()
    # the column starts at entry j and its entry 1 is entry 1 * 2 of the pointer (rows of 2 signals)
    assert "_scale_column(info + 1L);" in src and "v[2L] = " in src
    replay(cc, res)


def test_another_slice_of_a_2d_table_names_file_and_line(tmp_path) -> None:
    bad = _LAW.replace("scale_column(info[:, 1], 0.5)", "scale_column(info[1:, 1], 0.5)")
    mod = _law_module(tmp_path, bad, "column_law_bad")
    line = bad.splitlines().index("    scale_column(info[1:, 1], 0.5)") + 1
    with pytest.raises(ExportError, match=rf"column_law_bad\.py:{line}: cannot translate to C: .*\(slice\)"):
        generate_sources(mod.ColumnLaw(), plant=ARM)
