"""Tests of the ISV dataset: schema validation, atomic save/load, selection and splitting."""

from __future__ import annotations

import io
import json
import os
import signal
import socket
import subprocess
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from coachgan_envs.datasets import (
    CONDITION_NAMES,
    GOAL_SCHEMA,
    GOAL_SCHEMA_VERSION,
    SCHEMA,
    SCHEMA_VERSION,
    GoalISVDataset,
    ISVDataset,
    ISVDatasetError,
)

N_JOINTS = 3
ARM = {"n_joints": N_JOINTS, "link_lengths": [0.5, 0.4, 0.3], "base": [2.2, 0.0]}
META = {"arm": ARM, "env_id": "Tennis2D-v0", "env_kwargs": {"max_steps": 200, "gain": (1, 2)}}


def make_arrays(n: int = 20, seed: int = 0, n_joints: int = N_JOINTS) -> dict[str, np.ndarray]:
    """Random but schema-valid arrays; rows without contact hold NaN like the env writes."""
    rng = np.random.default_rng(seed)
    intercepted = rng.random(n) < 0.6
    success = intercepted & (rng.random(n) < 0.5)
    no_contact = ~intercepted
    bat = rng.normal(size=(n, 2))
    rebound = rng.normal(size=(n, 2))
    angles = rng.uniform(-np.pi, np.pi, size=(n, n_joints))
    wall = rng.uniform(0.0, 3.0, size=n)
    steps = rng.integers(0, 300, size=n)
    bat[no_contact] = np.nan
    rebound[no_contact] = np.nan
    angles[no_contact] = np.nan
    wall[~success] = np.nan
    steps[no_contact] = -1
    return {
        "condition": rng.normal(size=(n, len(CONDITION_NAMES))),
        "bat_position": bat,
        "rebound_velocity": rebound,
        "wall_impact_height": wall,
        "contact_joint_angles": angles,
        "contact_step": steps,
        "intercepted": intercepted,
        "success": success,
    }


def make_dataset(n: int = 20, seed: int = 0, **overrides: Any) -> ISVDataset:
    arrays = make_arrays(n, seed)
    metadata = overrides.pop("metadata", META)
    arrays.update(overrides)
    return ISVDataset(**arrays, metadata=metadata)


def make_row(i: int = 0) -> dict[str, Any]:
    return {
        "condition": [1.0, 2.0, -3.0, 4.0, 1.5 + i],
        "bat_position": [0.1, 0.2],
        "rebound_velocity": [-5.0, 2.0],
        "wall_impact_height": 1.4 + i,
        "contact_joint_angles": [0.1, -0.2, 0.3],
        "contact_step": 12 + i,
        "intercepted": True,
        "success": True,
    }


def assert_bitwise_equal(a: ISVDataset, b: ISVDataset) -> None:
    for name in ISVDataset.fields:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype, name
        assert x.shape == y.shape, name
        assert x.tobytes() == y.tobytes(), name
    assert a.metadata == b.metadata


def write_npz(path: Path, meta: Any = None, **arrays: Any) -> Path:
    """Craft an archive by hand, bypassing ISVDataset.save."""
    if meta is not None:
        arrays["__meta__"] = np.array(json.dumps(meta))
    np.savez(path, **arrays)
    return path


def valid_meta(**changes: Any) -> dict[str, Any]:
    meta = {
        "schema": SCHEMA,
        "version": SCHEMA_VERSION,
        "metadata": {"arm": ARM},
        "fields": list(ISVDataset.fields),
    }
    meta.update(changes)
    return meta


GOAL_META = {"arm": ARM, "distance_threshold": 0.02}


def make_goal_arrays() -> dict[str, np.ndarray]:
    """Four schema-valid goal-reaching rows; row 2 never reached the goal."""
    reached = np.array([True, True, False, True])
    fingertip = np.array([[0.1, 0.0], [0.0, 0.1], [np.nan, np.nan], [-0.1, 0.0]])
    angles = np.tile([0.1, 0.2, 0.3], (4, 1))
    angles[2] = np.nan
    return {
        "condition": fingertip[[0, 1, 0, 3]] + 0.01,
        "fingertip_at_goal": fingertip,
        "goal_joint_angles": angles,
        "goal_step": np.array([3, 5, -1, 9]),
        "goal_reached": reached,
        "final_fingertip": np.zeros((4, 2)),
        "final_joint_angles": np.zeros((4, 3)),
    }


def npy(arr: np.ndarray, shape: tuple[int, ...] | None = None) -> bytes:
    """``arr`` as the bytes of a .npy file whose header claims ``shape`` (default: its own)."""
    header = np.lib.format.header_data_from_array_1_0(arr)
    if shape is not None:
        header["shape"] = shape
    buffer = io.BytesIO()
    np.lib.format.write_array_header_1_0(buffer, header)
    buffer.write(np.ascontiguousarray(arr).tobytes())
    return buffer.getvalue()


def file_members(cls: type[ISVDataset | GoalISVDataset], arm: Any = ARM) -> dict[str, Any]:
    """The arrays of a valid file of ``cls`` (``__meta__`` included, its arm ``arm``)."""
    if cls is ISVDataset:
        arrays, schema, version, metadata = make_arrays(4), SCHEMA, SCHEMA_VERSION, {}
    else:
        arrays, schema, version = make_goal_arrays(), GOAL_SCHEMA, GOAL_SCHEMA_VERSION
        metadata = GOAL_META
    meta = {
        "schema": schema,
        "version": version,
        "metadata": {**metadata, "arm": arm},
        "fields": list(cls.fields),
    }
    return {**arrays, "__meta__": np.array(json.dumps(meta))}


def write_members(path: Path, members: dict[str, Any]) -> Path:
    """An archive of ``.npy`` members, each given as an array or as the bytes of a .npy file."""
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in members.items():
            archive.writestr(f"{name}.npy", data if isinstance(data, bytes) else npy(data))
    return path


# --- construction and validation ------------------------------------------------------------


def test_arrays_converted_to_schema_dtypes_and_read_only() -> None:
    arrays = make_arrays(8)
    arrays["contact_step"] = arrays["contact_step"].astype(np.float32)
    arrays["intercepted"] = arrays["intercepted"].astype(int)
    arrays["condition"] = arrays["condition"].astype(np.float32)
    ds = ISVDataset(**arrays, metadata=META)
    expected = {
        "condition": np.float64,
        "bat_position": np.float64,
        "rebound_velocity": np.float64,
        "wall_impact_height": np.float64,
        "contact_joint_angles": np.float64,
        "contact_step": np.int64,
        "intercepted": np.bool_,
        "success": np.bool_,
    }
    for name, dtype in expected.items():
        arr = getattr(ds, name)
        assert arr.dtype == dtype, name
        assert not arr.flags.writeable, name
        with pytest.raises(ValueError):
            arr[...] = 0
    assert len(ds) == 8
    assert ds.n_joints == N_JOINTS
    assert ds.arm == ARM
    np.testing.assert_array_equal(ds.intercepted, arrays["intercepted"].astype(bool))


def test_dataset_copies_its_inputs() -> None:
    arrays = make_arrays(5)
    ds = ISVDataset(**arrays, metadata=META)
    arrays["condition"][0, 0] = 123.0
    assert ds.condition[0, 0] != 123.0


def test_metadata_stored_as_its_json_round_trip() -> None:
    ds = make_dataset(3)
    assert ds.metadata["env_kwargs"]["gain"] == [1, 2]
    assert ds.metadata is not META


def test_fields_order() -> None:
    assert ISVDataset.fields == (
        "condition",
        "bat_position",
        "rebound_velocity",
        "wall_impact_height",
        "contact_joint_angles",
        "contact_step",
        "intercepted",
        "success",
    )


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("condition", np.zeros((10, 4)), r"condition must have shape \(n, 5\)"),
        ("condition", np.zeros(10), r"condition must have shape \(n, 5\)"),
        (
            "bat_position",
            np.zeros((10, 3)),
            r"bat_position must have shape \(n, 2\) with n=10 rows, got \(10, 3\)",
        ),
        ("rebound_velocity", np.zeros((9, 2)), r"rebound_velocity must have shape \(n, 2\)"),
        ("wall_impact_height", np.zeros((10, 1)), r"wall_impact_height must have shape \(n,\)"),
        ("contact_joint_angles", np.zeros((10, 0)), r"contact_joint_angles .* k >= 1"),
        ("contact_joint_angles", np.zeros(10), r"contact_joint_angles must have shape \(n, k\)"),
        ("contact_step", np.zeros(11, dtype=int), r"contact_step must have shape \(n,\)"),
        ("success", np.zeros(9, dtype=bool), r"success must have shape \(n,\)"),
        ("bat_position", np.full((10, 2), "a"), r"bat_position must hold numbers"),
        ("wall_impact_height", [None] * 10, r"wall_impact_height must hold numbers"),
    ],
)
def test_wrong_shapes_and_dtypes_rejected(field: str, value: Any, match: str) -> None:
    with pytest.raises(ISVDatasetError, match=match):
        make_dataset(10, **{field: value})


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_condition_rejected(bad: float) -> None:
    condition = make_arrays(6)["condition"]
    condition[4, 2] = bad
    with pytest.raises(ISVDatasetError, match=r"condition must be finite; rows \[4\]"):
        make_dataset(6, condition=condition)


def test_success_without_intercepted_rejected() -> None:
    arrays = make_arrays(6)
    arrays["intercepted"][:] = True
    arrays["intercepted"][2] = False
    arrays["success"][:] = False
    arrays["success"][2] = True
    with pytest.raises(ISVDatasetError, match=r"success requires intercepted; rows \[2\]"):
        ISVDataset(**arrays, metadata=META)


@pytest.mark.parametrize("field", ["intercepted", "success"])
def test_non_boolean_flags_rejected(field: str) -> None:
    arrays = make_arrays(6)
    arrays["intercepted"][:] = True
    values = arrays[field].astype(int)
    values[3] = 2
    arrays[field] = values
    with pytest.raises(ISVDatasetError, match=rf"{field} must be boolean.*\[3\]"):
        ISVDataset(**arrays, metadata=META)


@pytest.mark.parametrize(
    ("steps", "match"),
    [
        ([0, 1, -2], r"contact_step must be >= -1.*\[2\]"),
        ([0.0, 1.5, 2.0], r"contact_step must be integer-valued.*\[1\]"),
        ([0.0, np.nan, 2.0], r"contact_step must be integer-valued.*\[1\]"),
        # Refused, not wrapped to a negative or arbitrary int64.
        (np.array([0, 2**63 + 5, 1], dtype=np.uint64), r"contact_step must fit int64.*\[1\]"),
        ([0.0, 1.0, 2.0**63], r"contact_step must fit int64.*\[2\]"),
    ],
)
def test_bad_contact_step_rejected(steps: Any, match: str) -> None:
    with pytest.raises(ISVDatasetError, match=match):
        make_dataset(3, contact_step=np.array(steps))


def test_integer_valued_float_contact_step_accepted() -> None:
    ds = make_dataset(3, contact_step=np.array([-1.0, 0.0, 7.0]))
    np.testing.assert_array_equal(ds.contact_step, [-1, 0, 7])
    assert ds.contact_step.dtype == np.int64


@pytest.mark.parametrize(
    ("metadata", "match"),
    [
        ({"env_id": "Tennis2D-v0"}, r'metadata must contain "arm"'),
        ({"arm": [1, 2]}, r'metadata must contain "arm".*list'),
        ({"arm": ARM, "bad": object()}, r"metadata must be JSON-serialisable"),
        ({"arm": ARM, "x": float("nan")}, r"metadata must be JSON-serialisable"),
        ({"arm": ARM, "x": np.int64(3)}, r"metadata must be JSON-serialisable"),
        ([("arm", ARM)], r"metadata must be a dict, got list"),
        ({"arm": {**ARM, "n_joints": 4}}, r'metadata\["arm"\]\["n_joints"\] is 4'),
        (
            {"arm": {**ARM, "link_lengths": [0.5, -0.4, 0.3]}},
            r'metadata\["arm"\] is not a valid ArmSpec description: link_lengths must all be > 0',
        ),
        ({"arm": {**ARM, "colour": "red"}}, r"not a valid ArmSpec description.*colour"),
        (
            {"arm": {"link_lengths": [0.5, 0.4]}},
            r'metadata\["arm"\] has 2 links but contact_joint_angles has 3 columns',
        ),
    ],
)
def test_bad_metadata_rejected(metadata: Any, match: str) -> None:
    with pytest.raises(ISVDatasetError, match=match):
        make_dataset(4, metadata=metadata)


def test_deeply_nested_metadata_rejected() -> None:
    deep: list[Any] = []
    for _ in range(10**5):
        deep = [deep]
    with pytest.raises(ISVDatasetError, match="not nested too deeply"):
        make_dataset(4, metadata={"arm": ARM, "x": deep})


@pytest.mark.parametrize(
    "field", ["bat_position", "rebound_velocity", "wall_impact_height", "contact_joint_angles"]
)
@pytest.mark.parametrize("bad", [np.inf, -np.inf])
def test_infinities_rejected_where_nan_marks_a_missing_event(field: str, bad: float) -> None:
    value = make_arrays(6, seed=1)[field]
    value[2] = bad
    with pytest.raises(ISVDatasetError, match=rf"{field} must be finite or NaN; rows \[2\]"):
        make_dataset(6, seed=1, **{field: value})


def test_empty_dataset() -> None:
    ds = ISVDataset.empty(N_JOINTS, META)
    assert len(ds) == 0
    assert ds.n_joints == N_JOINTS
    assert ds.contact_joint_angles.shape == (0, N_JOINTS)
    assert ds.condition.shape == (0, 5)
    assert ds.intercepted.dtype == np.bool_
    with pytest.raises(ISVDatasetError, match="n_joints must be an integer >= 1"):
        ISVDataset.empty(0, META)


# --- from_rows ------------------------------------------------------------------------------


def test_from_rows_builds_columns() -> None:
    ds = ISVDataset.from_rows([make_row(0), make_row(1)], META, n_joints=N_JOINTS)
    assert len(ds) == 2
    np.testing.assert_array_equal(ds.wall_impact_height, [1.4, 2.4])
    np.testing.assert_array_equal(ds.condition[:, 4], [1.5, 2.5])
    np.testing.assert_array_equal(ds.contact_step, [12, 13])
    assert ds.contact_step.dtype == np.int64
    assert ds.success.all()
    assert ds.contact_joint_angles.shape == (2, N_JOINTS)


def test_from_rows_accepts_nan_no_contact_row() -> None:
    row = make_row()
    row.update(
        bat_position=[np.nan, np.nan],
        rebound_velocity=[np.nan, np.nan],
        wall_impact_height=np.nan,
        contact_joint_angles=[np.nan] * N_JOINTS,
        contact_step=-1,
        intercepted=False,
        success=False,
    )
    ds = ISVDataset.from_rows([make_row(), row], META, n_joints=N_JOINTS)
    assert np.isnan(ds.bat_position[1]).all()
    assert ds.contact_step[1] == -1
    assert not ds.intercepted[1]


def test_from_rows_empty_list() -> None:
    ds = ISVDataset.from_rows([], META, n_joints=N_JOINTS)
    assert len(ds) == 0
    assert ds.contact_joint_angles.shape == (0, 3)


def test_from_rows_missing_key() -> None:
    row = make_row()
    del row["success"]
    with pytest.raises(ISVDatasetError, match=r"row 1 has missing keys \['success'\]"):
        ISVDataset.from_rows([make_row(), row], META, n_joints=N_JOINTS)


def test_from_rows_extra_key() -> None:
    row = make_row()
    row["reward"] = 1.0
    with pytest.raises(ISVDatasetError, match=r"unexpected keys \['reward'\]"):
        ISVDataset.from_rows([row], META, n_joints=N_JOINTS)


def test_from_rows_wrong_joint_count() -> None:
    with pytest.raises(ISVDatasetError, match=r"row 0 contact_joint_angles must have shape \(4,\)"):
        ISVDataset.from_rows([make_row()], META, n_joints=4)


def test_from_rows_row_validation_applies() -> None:
    row = make_row()
    row["intercepted"] = False
    with pytest.raises(ISVDatasetError, match="success requires intercepted"):
        ISVDataset.from_rows([row], META, n_joints=N_JOINTS)


# --- save / load ----------------------------------------------------------------------------


def test_save_load_round_trip_is_exact(tmp_path: Path) -> None:
    ds = make_dataset(50, seed=3)
    assert np.isnan(ds.bat_position).any() and (~np.isnan(ds.bat_position)).any()
    path = ds.save(tmp_path / "isv.npz")
    assert path == tmp_path / "isv.npz"
    loaded = ISVDataset.load(path)
    assert_bitwise_equal(ds, loaded)
    assert loaded.equals(ds)
    assert loaded.metadata == json.loads(json.dumps(META))


def test_saved_file_holds_no_pickles_and_documents_schema(tmp_path: Path) -> None:
    path = make_dataset(5).save(tmp_path / "isv.npz")
    with np.load(path, allow_pickle=False) as npz:
        assert set(npz.files) == {*ISVDataset.fields, "__meta__"}
        meta_arr = npz["__meta__"]
        assert meta_arr.ndim == 0 and meta_arr.dtype.kind == "U"
        meta = json.loads(meta_arr.item())
        assert all(npz[name].dtype != object for name in npz.files)
    assert meta["schema"] == SCHEMA
    assert meta["version"] == SCHEMA_VERSION
    assert meta["fields"] == list(ISVDataset.fields)
    assert meta["metadata"]["arm"] == ARM


def test_empty_dataset_round_trip(tmp_path: Path) -> None:
    ds = ISVDataset.empty(N_JOINTS, META)
    loaded = ISVDataset.load(ds.save(tmp_path / "empty.npz"))
    assert len(loaded) == 0
    assert loaded.contact_joint_angles.shape == (0, N_JOINTS)
    assert_bitwise_equal(ds, loaded)


def test_npz_suffix_appended_and_parents_created(tmp_path: Path) -> None:
    path = make_dataset(4).save(tmp_path / "a" / "b" / "isv.data")
    assert path == tmp_path / "a" / "b" / "isv.data.npz"
    assert path.is_file()
    assert ISVDataset.load(path).equals(make_dataset(4))


def test_save_leaves_no_temp_files_and_replaces_existing(tmp_path: Path) -> None:
    target = tmp_path / "isv.npz"
    make_dataset(4, seed=1).save(target)
    new = make_dataset(7, seed=2)
    new.save(target)
    assert os.listdir(tmp_path) == ["isv.npz"]
    assert ISVDataset.load(target).equals(new)


def test_failed_save_keeps_old_file_and_removes_temp(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "isv.npz"
    old = make_dataset(4, seed=1)
    old.save(target)
    old_bytes = target.read_bytes()

    def failing_replace(src: Any, dst: Any) -> None:
        assert Path(src).is_file() and Path(src).parent == tmp_path
        raise OSError("disk on fire")

    monkeypatch.setattr(os, "replace", failing_replace)
    with pytest.raises(OSError, match="disk on fire"):
        make_dataset(9, seed=2).save(target)
    assert os.listdir(tmp_path) == ["isv.npz"]
    assert target.read_bytes() == old_bytes
    assert ISVDataset.load(target).equals(old)


def test_failed_write_removes_temp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def failing_savez(*args: Any, **kwargs: Any) -> None:
        raise RuntimeError("interrupted")

    monkeypatch.setattr(np, "savez", failing_savez)
    with pytest.raises(RuntimeError, match="interrupted"):
        make_dataset(3).save(tmp_path / "isv.npz")
    assert os.listdir(tmp_path) == []


def test_load_missing_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        ISVDataset.load(tmp_path / "nope.npz")


def test_load_truncated_file(tmp_path: Path) -> None:
    path = make_dataset(30).save(tmp_path / "isv.npz")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ISVDatasetError, match="is not a readable ISV dataset file"):
        ISVDataset.load(path)


def test_load_random_bytes(tmp_path: Path) -> None:
    path = tmp_path / "junk.npz"
    path.write_bytes(np.random.default_rng(0).bytes(4096))
    with pytest.raises(ISVDatasetError, match=r"is not an ISV dataset \(\.npz\) file"):
        ISVDataset.load(path)


def test_load_bare_npy(tmp_path: Path) -> None:
    path = tmp_path / "array.npy"
    np.save(path, np.zeros(3))
    with pytest.raises(ISVDatasetError, match="single .npy array"):
        ISVDataset.load(path)


def test_load_without_meta(tmp_path: Path) -> None:
    path = write_npz(tmp_path / "x.npz", **make_arrays(4))
    with pytest.raises(ISVDatasetError, match="has no __meta__ entry"):
        ISVDataset.load(path)


def test_load_wrong_schema(tmp_path: Path) -> None:
    path = write_npz(tmp_path / "x.npz", valid_meta(schema="other.thing"), **make_arrays(4))
    with pytest.raises(ISVDatasetError, match=r"schema 'other.thing', expected 'coachgan.isv'"):
        ISVDataset.load(path)


@pytest.mark.parametrize("version", [2, 0, "1", True, None])
def test_load_wrong_version(tmp_path: Path, version: Any) -> None:
    path = write_npz(tmp_path / "x.npz", valid_meta(version=version), **make_arrays(4))
    with pytest.raises(ISVDatasetError, match=r"schema version .*; supported versions: 1"):
        ISVDataset.load(path)


def test_load_missing_field(tmp_path: Path) -> None:
    arrays = make_arrays(4)
    del arrays["rebound_velocity"]
    path = write_npz(tmp_path / "x.npz", valid_meta(), **arrays)
    with pytest.raises(ISVDatasetError, match=r"missing fields \['rebound_velocity'\]"):
        ISVDataset.load(path)


def test_load_extra_field(tmp_path: Path) -> None:
    path = write_npz(tmp_path / "x.npz", valid_meta(), reward=np.zeros(4), **make_arrays(4))
    with pytest.raises(ISVDatasetError, match=r"unexpected fields \['reward'\]"):
        ISVDataset.load(path)


def test_load_meta_fields_mismatch(tmp_path: Path) -> None:
    meta = valid_meta(fields=list(ISVDataset.fields)[:-1])
    path = write_npz(tmp_path / "x.npz", meta, **make_arrays(4))
    with pytest.raises(ISVDatasetError, match="__meta__ lists fields"):
        ISVDataset.load(path)


def test_load_meta_not_json(tmp_path: Path) -> None:
    path = tmp_path / "x.npz"
    np.savez(path, __meta__=np.array("{not json"), **make_arrays(4))
    with pytest.raises(ISVDatasetError, match="__meta__ is not valid JSON"):
        ISVDataset.load(path)


def test_load_refuses_pickled_object_array(tmp_path: Path) -> None:
    arrays: dict[str, Any] = make_arrays(4)
    arrays["wall_impact_height"] = np.array([1.0, None, "x", 2.0], dtype=object)
    path = write_npz(tmp_path / "x.npz", valid_meta(), **arrays)
    with pytest.raises(ISVDatasetError, match="is not a readable ISV dataset file.*pickle"):
        ISVDataset.load(path)


def test_load_validates_arrays(tmp_path: Path) -> None:
    arrays = make_arrays(4)
    arrays["contact_step"] = np.array([0, 1, -5, 2])
    path = write_npz(tmp_path / "x.npz", valid_meta(), **arrays)
    with pytest.raises(ISVDatasetError, match=r"x\.npz: contact_step must be >= -1"):
        ISVDataset.load(path)


def test_load_validates_metadata(tmp_path: Path) -> None:
    path = write_npz(tmp_path / "x.npz", valid_meta(metadata={"env_id": "X"}), **make_arrays(4))
    with pytest.raises(ISVDatasetError, match='metadata must contain "arm"'):
        ISVDataset.load(path)


def _deep_meta(path: Path, members: dict[str, Any]) -> None:
    members["__meta__"] = np.array("[" * 10**5 + "]" * 10**5)


def _huge_header(path: Path, members: dict[str, Any]) -> None:
    condition = members["condition"]
    members["condition"] = npy(condition, shape=(10**12, condition.shape[1]))


def _set_row(field: str, row: int, value: Any) -> Callable[[Path, dict[str, Any]], None]:
    def edit(path: Path, members: dict[str, Any]) -> None:
        members[field] = members[field].copy()
        members[field][row] = value

    return edit


def _arm(arm: dict[str, Any]) -> Callable[[Path, dict[str, Any]], None]:
    def edit(path: Path, members: dict[str, Any]) -> None:
        cls = ISVDataset if "bat_position" in members else GoalISVDataset
        members["__meta__"] = file_members(cls, arm)["__meta__"]

    return edit


def _uint64_step(field: str) -> Callable[[Path, dict[str, Any]], None]:
    def edit(path: Path, members: dict[str, Any]) -> None:
        steps = members[field].astype(np.uint64)  # a -1 turns 2**64 - 1, refused as well
        steps[1] = 2**63 + 5
        members[field] = steps

    return edit


def _text_file(path: Path, members: dict[str, Any]) -> None:
    path.write_text("condition_x,condition_y,goal_step\n0.1,0.2,3\n")


_BAD_ARM = {**ARM, "link_lengths": [0.5, -0.4, 0.3]}


@pytest.mark.parametrize(
    ("cls", "edit", "match"),
    [
        (ISVDataset, _uint64_step("contact_step"), r"contact_step must fit int64.*rows \[0, 1\]"),
        (GoalISVDataset, _uint64_step("goal_step"), r"goal_step must fit int64.*rows \[1, 2\]"),
        (ISVDataset, _deep_meta, "__meta__ is nested too deeply"),
        (GoalISVDataset, _deep_meta, "__meta__ is nested too deeply"),
        (ISVDataset, _huge_header, r"claims shape \(1000000000000, 5\) of float64"),
        (GoalISVDataset, _huge_header, r"claims shape \(1000000000000, 2\) of float64"),
        (ISVDataset, _text_file, r"is not an ISV dataset \(\.npz\) file"),
        (GoalISVDataset, _text_file, r"is not an ISV dataset \(\.npz\) file"),
        (ISVDataset, _set_row("bat_position", 1, np.inf), r"bat_position must be finite or NaN"),
        (
            ISVDataset,
            _set_row("wall_impact_height", 3, -np.inf),
            r"wall_impact_height must be finite or NaN; rows \[3\]",
        ),
        (
            GoalISVDataset,
            _set_row("fingertip_at_goal", 2, np.inf),  # row 2 never reached: NaN, not inf
            r"fingertip_at_goal must be finite or NaN; rows \[2\]",
        ),
        (
            GoalISVDataset,
            _set_row("final_joint_angles", 0, np.inf),
            r"final_joint_angles must be finite; rows \[0\]",
        ),
        (ISVDataset, _arm(_BAD_ARM), r'metadata\["arm"\] is not a valid ArmSpec description'),
        (GoalISVDataset, _arm(_BAD_ARM), r'metadata\["arm"\] is not a valid ArmSpec description'),
        (GoalISVDataset, _arm({**ARM, "link_lengths": [0.5]}), r"has 1 links but goal_joint"),
    ],
)
def test_load_refuses_bad_files_naming_them(
    tmp_path: Path,
    cls: type[ISVDataset | GoalISVDataset],
    edit: Callable[[Path, dict[str, Any]], None],
    match: str,
) -> None:
    path = tmp_path / "bad.npz"
    members = file_members(cls)
    cls.load(write_members(path, members))  # valid as written
    path.unlink()
    edit(path, members)
    if not path.exists():
        write_members(path, members)
    with pytest.raises(ISVDatasetError, match=match) as raised:
        cls.load(path)
    assert str(path) in str(raised.value)


def test_load_reads_members_of_either_npy_version_and_compressed(tmp_path: Path) -> None:
    ds = make_dataset(6)
    arrays = {name: getattr(ds, name) for name in ISVDataset.fields}
    path = tmp_path / "compressed.npz"
    np.savez_compressed(path, __meta__=np.array(json.dumps(valid_meta())), **arrays)
    assert ISVDataset.load(path).equals(make_dataset(6, metadata={"arm": ARM}))
    members = file_members(ISVDataset)
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, members["condition"], version=(2, 0))
    members["condition"] = buffer.getvalue()
    loaded = ISVDataset.load(write_members(tmp_path / "v2.npz", members))
    assert loaded.equals(ISVDataset(**make_arrays(4), metadata={"arm": ARM}))


# --- interrupted saves ----------------------------------------------------------------------


def temp_name(target: str, pid: int, host: str | None = None) -> str:
    """The documented name of a temporary file of a save to ``target`` by process ``pid``."""
    return f".{target}.{host or socket.gethostname()}.{pid}.k2x_9q.tmp.npz"


def dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()  # reaped: no zombie answers signal 0
    return proc.pid


_KILLED_SAVE = """
import os, sys, time
import numpy as np
from coachgan_envs.datasets import ISVDataset

n = 200_000
ds = ISVDataset(
    condition=np.zeros((n, 5)), bat_position=np.zeros((n, 2)), rebound_velocity=np.zeros((n, 2)),
    wall_impact_height=np.zeros(n), contact_joint_angles=np.zeros((n, 3)),
    contact_step=np.zeros(n, dtype=int), intercepted=np.zeros(n, dtype=bool),
    success=np.zeros(n, dtype=bool), metadata={"arm": {"link_lengths": [0.5, 0.4, 0.3]}},
)

def stall(src, dst):  # the whole file is written and synced: stop just before the rename
    print(os.path.getsize(src), flush=True)
    time.sleep(60)

os.replace = stall
ds.save(sys.argv[1])
"""


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_next_save_removes_the_temp_file_of_a_killed_save(tmp_path: Path, sig: int) -> None:
    target = tmp_path / "isv.npz"
    proc = subprocess.Popen(
        [sys.executable, "-c", _KILLED_SAVE, str(target)], stdout=subprocess.PIPE, text=True
    )
    try:
        size = int(proc.stdout.readline())  # the save is in its last step
    finally:
        proc.send_signal(sig)
        proc.wait(timeout=30)
    (left,) = os.listdir(tmp_path)
    assert left.startswith(f".isv.npz.{socket.gethostname()}.{proc.pid}.")
    assert (tmp_path / left).stat().st_size == size > 10**7  # the whole dataset, left behind
    ds = make_dataset(5)
    ds.save(target)
    assert os.listdir(tmp_path) == ["isv.npz"]
    assert ISVDataset.load(target).equals(ds)


def test_save_removes_only_dead_writers_temp_files_of_its_target(tmp_path: Path) -> None:
    dead = dead_pid()
    stale = temp_name("isv.npz", dead)
    kept = [
        temp_name("isv.npz", os.getpid()),  # a live writer (another thread, say)
        temp_name("isv.npz", os.getppid()),
        temp_name("other.npz", dead),  # another target
        temp_name("isv.npz", dead, host="elsewhere"),  # another host's pids mean nothing here
        f".isv.npz.{socket.gethostname()}.{dead}.npz.x.tmp.npz",  # no temp name of isv.npz
    ]
    for name in [stale, *kept]:
        (tmp_path / name).write_bytes(b"partial")
    make_dataset(3).save(tmp_path / "isv.npz")
    assert sorted(os.listdir(tmp_path)) == sorted(["isv.npz", *kept])


# --- selection, splitting, concatenation ----------------------------------------------------


def test_filter_successful_and_intercepted_only() -> None:
    ds = make_dataset(40, seed=5)
    good = ds.successful()
    assert len(good) == int(ds.success.sum()) > 0
    assert good.success.all()
    np.testing.assert_array_equal(good.condition, ds.condition[ds.success])
    hit = ds.intercepted_only()
    assert len(hit) == int(ds.intercepted.sum())
    assert hit.intercepted.all()
    assert hit.metadata == ds.metadata
    mask = np.arange(40) % 3 == 0
    np.testing.assert_array_equal(ds.filter(mask).contact_step, ds.contact_step[mask])


@pytest.mark.parametrize("mask", [np.ones(39, dtype=bool), np.ones(40, dtype=int), [1, 0] * 20])
def test_filter_rejects_bad_mask(mask: Any) -> None:
    with pytest.raises(ISVDatasetError, match=r"mask must be a boolean array of shape \(40,\)"):
        make_dataset(40).filter(mask)


def test_getitem() -> None:
    ds = make_dataset(10)
    part = ds[2:5]
    assert isinstance(part, ISVDataset)
    np.testing.assert_array_equal(part.condition, ds.condition[2:5])
    picked = ds[[7, 1, 1]]
    np.testing.assert_array_equal(picked.contact_step, ds.contact_step[[7, 1, 1]])
    mask = np.zeros(10, dtype=bool)
    mask[[0, 9]] = True
    assert len(ds[mask]) == 2
    assert len(ds[[]]) == 0
    with pytest.raises(TypeError, match="one-row dataset"):
        ds[3]
    with pytest.raises(IndexError):
        ds[[10]]


def test_split_disjoint_covering_sized() -> None:
    ds = make_dataset(50, seed=7)
    # Each row has a distinct condition, so the condition rows identify it.
    ids = {row.tobytes(): i for i, row in enumerate(ds.condition)}
    train, val = ds.split(val_fraction=0.2, seed=1)
    assert len(val) == 10 and len(train) == 40
    train_ids = {ids[row.tobytes()] for row in train.condition}
    val_ids = {ids[row.tobytes()] for row in val.condition}
    assert train_ids.isdisjoint(val_ids)
    assert train_ids | val_ids == set(range(50))
    assert train.metadata == val.metadata == ds.metadata


def test_split_seeded() -> None:
    ds = make_dataset(50, seed=7)
    a_train, a_val = ds.split(0.3, seed=4)
    b_train, b_val = ds.split(0.3, seed=4)
    assert a_train.equals(b_train) and a_val.equals(b_val)
    c_train, c_val = ds.split(0.3, seed=5)
    assert not a_val.equals(c_val)
    assert len(c_val) == len(a_val) == 15


@pytest.mark.parametrize(
    ("n", "fraction", "n_val"), [(0, 0.2, 0), (1, 0.9, 0), (2, 0.01, 1), (2, 0.99, 1), (5, 0.5, 2)]
)
def test_split_edge_sizes(n: int, fraction: float, n_val: int) -> None:
    train, val = make_dataset(n).split(fraction)
    assert len(val) == n_val
    assert len(train) == n - n_val


@pytest.mark.parametrize("fraction", [0.0, 1.0, -0.1, 1.5, float("nan")])
def test_split_rejects_bad_fraction(fraction: float) -> None:
    with pytest.raises(ValueError, match="val_fraction"):
        make_dataset(10).split(fraction)


def test_concatenate() -> None:
    a, b = make_dataset(4, seed=1), make_dataset(6, seed=2)
    ab = ISVDataset.concatenate([a, b])
    assert len(ab) == 10
    np.testing.assert_array_equal(ab.condition, np.concatenate([a.condition, b.condition]))
    assert ab[:4].equals(a) and ab[4:].equals(b)
    assert ISVDataset.concatenate([a, ISVDataset.empty(N_JOINTS, META)]).equals(a)


def test_concatenate_rejects_mismatch() -> None:
    a = make_dataset(4)
    arm4 = {**ARM, "n_joints": 4, "link_lengths": [0.4, 0.4, 0.3, 0.3]}
    wider = ISVDataset(**make_arrays(3, n_joints=4), metadata={"arm": arm4})
    with pytest.raises(ISVDatasetError, match="n_joints=4"):
        ISVDataset.concatenate([a, wider])
    other_arm = make_dataset(4, metadata={"arm": {**ARM, "base": [0.0, 0.0]}})
    with pytest.raises(ISVDatasetError, match=r'different metadata\["arm"\]'):
        ISVDataset.concatenate([a, other_arm])
    with pytest.raises(ISVDatasetError, match="at least one"):
        ISVDataset.concatenate([])


def test_concatenate_takes_an_arm_saved_under_the_old_tool_names() -> None:
    new = make_dataset(4, metadata={"arm": {**ARM, "tool_length": 0.15, "tool_radius": 0.03}})
    old = make_dataset(3, metadata={"arm": {**ARM, "bat_length": 0.15, "bat_radius": 0.03}})
    assert len(ISVDataset.concatenate([new, old])) == 7


def test_equals() -> None:
    a = make_dataset(10)
    assert a.equals(make_dataset(10))
    assert not a.equals(make_dataset(10, seed=1))
    assert not a.equals(make_dataset(10, metadata={"arm": ARM}))
    assert not a.equals(a.condition)


# --- summary --------------------------------------------------------------------------------


def test_summary_numbers() -> None:
    nan = np.nan
    ds = ISVDataset(
        condition=[[0, 1, 2, 3, 1.0], [0, 1, 2, 3, 2.0], [0, 1, 2, 3, 1.5], [0, 1, 2, 3, 1.0]],
        bat_position=[[0, 0], [0, 0], [0, 0], [nan, nan]],
        rebound_velocity=[[1, 1], [1, 1], [1, 1], [nan, nan]],
        wall_impact_height=[1.25, 1.5, nan, nan],
        contact_joint_angles=[[0, 0, 0], [0, 0, 0], [0, 0, 0], [nan, nan, nan]],
        contact_step=[3, 4, 5, -1],
        intercepted=[True, True, True, False],
        success=[True, True, False, False],
        metadata=META,
    )
    s = ds.summary()
    assert s["n"] == 4
    assert s["n_intercepted"] == 3 and s["n_success"] == 2
    assert s["intercept_rate"] == pytest.approx(0.75)
    assert s["success_rate"] == pytest.approx(0.5)
    # |1.25 - 1.0| = 0.25 and |1.5 - 2.0| = 0.5
    assert s["mean_abs_height_error"] == pytest.approx(0.375)


def test_summary_without_successes() -> None:
    ds = make_dataset(6, success=np.zeros(6, dtype=bool))
    s = ds.summary()
    assert s["n_success"] == 0 and s["success_rate"] == 0.0
    assert np.isnan(s["mean_abs_height_error"])
    empty = ISVDataset.empty(N_JOINTS, META).summary()
    assert empty["n"] == 0 and np.isnan(empty["intercept_rate"])
