"""Property tests of the file readers: any content gives a result or a library error with a
message, never another exception (hypothesis, derandomised for CI)."""

from __future__ import annotations

import string
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vehicle_eom.runtime.errors import VehicleEOMError
from vehicle_eom.runtime.inputs.data import read_measurement, read_table
from vehicle_eom.runtime.inputs.params import read_parameter_file
from vehicle_eom.runtime.inputs.scenario import load_scenario
from vehicle_eom.runtime.model import read_manifest
from vehicle_eom.runtime.studies.sweep import read_ranges

SETTINGS = settings(max_examples=150, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow])
MANIFEST = read_manifest()
NAMES = ["mu", "m", "alpha", "duration", "output_step", "initial_speed", "approach", "tyre", "dof", "name", "kind",
         "t", "v", "n_d", "scenario", "inputs", "ranges", "parameters", "phi_p", "gear"]  # fmt: skip

# TOML-like text: tables, keys, numbers, strings, arrays, and plain noise
toml_value = st.one_of(
    st.integers(-10**6, 10**6).map(str), st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.text(string.ascii_letters, max_size=6).map(lambda s: f'"{s}"'),
    st.lists(st.integers(-5, 5), max_size=3).map(str), st.sampled_from(["true", "nan", "inf", "-inf", "[", '"']),
)  # fmt: skip
toml_line = st.one_of(
    st.builds(lambda k, v: f"{k} = {v}", st.sampled_from(NAMES), toml_value),
    st.sampled_from(["[scenario]", "[inputs]", "[parameters]", "[ranges]", "[inputs.phi_p]", "[[x]]"]),
    st.text(max_size=20),
)
toml_text = st.lists(toml_line, max_size=12).map("\n".join)
csv_cell = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["", "x", "1e400", " 3"]),
    st.text(max_size=4),
)
csv_text = st.builds(
    lambda head, rows: "\n".join([",".join(head)] + [",".join(r) for r in rows]),
    st.lists(st.sampled_from(["t", "v", "n_d", "M", "q", "omega_d", "x", ""]), min_size=0, max_size=4),
    st.lists(st.lists(csv_cell, max_size=5), max_size=6),
)


def _file(content, suffix: str) -> Path:
    path = Path(tempfile.mkdtemp(prefix="vehicle-eom-prop-")) / f"input{suffix}"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return path


def _library_error_or_result(fn, *args):
    try:
        fn(*args)
    except VehicleEOMError as err:
        assert str(err).strip(), "a library error has a message"


@SETTINGS
@given(st.one_of(toml_text, st.binary(max_size=64)))
def test_toml_readers(content):
    path = _file(content, ".toml")
    _library_error_or_result(load_scenario, path)
    _library_error_or_result(read_parameter_file, path, MANIFEST)
    _library_error_or_result(read_ranges, path, MANIFEST)


@SETTINGS
@given(st.one_of(csv_text, st.binary(max_size=64)))
def test_csv_readers(content):
    path = _file(content, ".csv")
    _library_error_or_result(read_table, path)
    _library_error_or_result(read_measurement, path, ["t", "v", "n_d"], 10.0)
