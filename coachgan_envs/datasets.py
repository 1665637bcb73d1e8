"""Datasets of CoachGAN intermediate state variables (ISV) recorded from episodes.

One row describes one finished episode: the conditions it started from and the intermediate
state variables of its key event, the quantities a CoachGAN coach learns to propose. Two
schemas: :class:`ISVDataset` for Tennis2D (the event is the first bat contact) and
:class:`GoalISVDataset` for the planar reachers (the event is reaching the goal).

Schema ``coachgan.isv``, version 1 (``n`` rows, ``k`` arm joints, SI units):

=========================  ============  =======  ==================================================
field                      shape         dtype    meaning
=========================  ============  =======  ==================================================
``condition``              ``(n, 5)``    float64  ball launch x, y [m], vx, vy [m/s] and wall target
                                                  height [m] (:data:`CONDITION_NAMES`); finite
``bat_position``           ``(n, 2)``    float64  bat centre at first bat contact [m]; finite or NaN
``rebound_velocity``       ``(n, 2)``    float64  ball velocity just after first bat contact [m/s];
                                                  finite or NaN
``wall_impact_height``     ``(n,)``      float64  height of the ball's wall impact after the hit
                                                  [m]; finite or NaN
``contact_joint_angles``   ``(n, k)``    float64  arm joint angles at first bat contact [rad];
                                                  finite or NaN
``contact_step``           ``(n,)``      int64    env step of first bat contact, ``-1`` if none
``intercepted``            ``(n,)``      bool     the ball's first contact with the arm was the bat
``success``                ``(n,)``      bool     intercepted and the ball then reached the wall
=========================  ============  =======  ==================================================

Rows without a bat contact (or without a wall impact) hold NaN in the fields that describe it;
no field holds an infinity.

Schema ``coachgan.goal_isv``, version 1, one row per episode of a planar reacher
(:class:`~coachgan_envs.reacher.planar.PlanarReacherEnv`), the fields named as its ``info``
entries:

=========================  ============  =======  ==================================================
field                      shape         dtype    meaning
=========================  ============  =======  ==================================================
``condition``              ``(n, 2)``    float64  goal (target) position x, y [m]; finite
``fingertip_at_goal``      ``(n, 2)``    float64  fingertip after the first step within the goal
                                                  radius [m]; finite or NaN
``goal_joint_angles``      ``(n, k)``    float64  joint angles after that step [rad]; finite or NaN
``goal_step``              ``(n,)``      int64    that step (1 = the first after reset), ``-1`` if
                                                  the goal was never reached
``goal_reached``           ``(n,)``      bool     some step ended within the goal radius
``final_fingertip``        ``(n, 2)``    float64  fingertip after the last step [m]; finite
``final_joint_angles``     ``(n, k)``    float64  joint angles after the last step [rad]; finite
=========================  ============  =======  ==================================================

Rows whose goal was never reached hold NaN in ``fingertip_at_goal`` and ``goal_joint_angles``,
the others finite values. Its metadata must also hold ``"distance_threshold"``, the goal radius
[m] > 0. Either fingertip can be a teacher's ISV: the first within the radius marks the event
of reaching (it lies towards the rim of the goal disc, where the arm came in), the last is
where the reach settled.

Integer fields accept any integer or integer-valued float dtype whose values fit int64; flags
accept booleans or 0/1.

Besides the arrays a dataset carries JSON ``metadata``, which must hold ``"arm"``, the arm
description dict (``ArmSpec.to_dict()``, a valid :class:`~coachgan_envs.arm.ArmSpec` with one
link per column of the joint angles), and may hold anything else JSON can represent, e.g.
``"env_id"`` and ``"env_kwargs"``.

On disk a dataset is one ``.npz`` archive holding one ``.npy`` member per array field plus
``__meta__``, a 0-d unicode array with the JSON document
``{"schema": "coachgan.isv", "version": 1, "metadata": {...}, "fields": [...]}`` (with the
schema's name and version). Nothing in the file is pickled, so loading never executes code from
it. A change of the layout bumps the schema's version (:data:`SCHEMA_VERSION`,
:data:`GOAL_SCHEMA_VERSION`); ``load`` refuses versions it does not know rather than guess.
``load`` reads each member only after checking that its ``.npy`` header (format 1.0 or 2.0)
describes exactly the bytes the member holds, so a forged shape cannot ask for any amount of
memory.

Minari (the ``minari`` extra): :func:`record_minari_dataset` writes whole expert episodes
(observations, actions, rewards and every step's ``info``, the ISV among them) as a Minari
dataset whose ``recover_environment()`` makes the env again, and
:meth:`ISVDataset.from_minari` / :meth:`GoalISVDataset.from_minari` build the rows the
recorders would have made of those episodes. The ``.npz`` file stays the format of an ISV
dataset: one file holding just the rows a teacher learns from, read and written with numpy
alone, where a Minari dataset is a folder of every step that needs minari (h5py, and jax to
write it).
"""

from __future__ import annotations

import io
import json
import math
import os
import sys
import zipfile
import zlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

import numpy as np

from coachgan_envs.arm import ArmSpec
from coachgan_envs.atomic import atomic_write
from coachgan_envs.checks import check_int
from coachgan_envs.tennis.court import CONDITION_NAMES

if TYPE_CHECKING:
    from minari import MinariDataset

SCHEMA = "coachgan.isv"
SCHEMA_VERSION = 1
#: Versions :meth:`ISVDataset.load` can read.
SUPPORTED_VERSIONS = (1,)
GOAL_SCHEMA = "coachgan.goal_isv"
GOAL_SCHEMA_VERSION = 1
#: Versions :meth:`GoalISVDataset.load` can read.
GOAL_SUPPORTED_VERSIONS = (1,)

_META_KEY = "__meta__"
#: What numpy, zipfile and zlib raise on a damaged archive (BadZipFile for a broken zip directory
#: or CRC, EOFError/ValueError for a truncated member or a broken .npy header, zlib.error for
#: broken compressed data, NotImplementedError/RuntimeError for unsupported or encrypted members).
_READ_ERRORS = (
    zipfile.BadZipFile,
    OSError,
    ValueError,
    EOFError,
    zlib.error,
    NotImplementedError,
    RuntimeError,
)
_NPY_MAGIC = b"\x93NUMPY"
_INT64_MAX = np.iinfo(np.int64).max


class ISVDatasetError(ValueError):
    """A file or array that does not follow the ISV dataset schema."""


def _numeric(name: str, value: Any, kinds: str) -> np.ndarray:
    """``value`` as an array whose dtype kind is in ``kinds``, else :class:`ISVDatasetError`."""
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nested sequences and the like
        raise ISVDatasetError(f"{name} must be a numeric array: {exc}") from exc
    if arr.dtype.kind not in kinds:
        raise ISVDatasetError(f"{name} must hold numbers, got dtype {arr.dtype}")
    return arr


def _check_shape(name: str, arr: np.ndarray, n: int, shape: tuple[int, ...], text: str) -> None:
    if arr.shape != shape:
        raise ISVDatasetError(f"{name} must have shape {text} with n={n} rows, got {arr.shape}")


def _frozen(arr: np.ndarray, dtype: type) -> np.ndarray:
    """A read-only copy, so no caller can change a dataset behind its validation."""
    out = np.array(arr, dtype=dtype, copy=True)
    out.flags.writeable = False
    return out


def _first_rows(mask: np.ndarray, limit: int = 5) -> list[int]:
    return np.flatnonzero(mask)[:limit].tolist()


def _as_float(
    name: str, value: Any, n: int, shape: tuple[int, ...], text: str, nan_ok: bool = False
) -> np.ndarray:
    """``value`` as a read-only float64 array of ``shape``, finite (or NaN, where ``nan_ok``:
    the schema's marker of a missing event; never an infinity)."""
    arr = _numeric(name, value, "iuf")
    _check_shape(name, arr, n, shape, text)
    with np.errstate(over="ignore"):  # a long double beyond float64 turns inf, refused below
        out = _frozen(arr, np.float64)
    bad = np.isinf(out) if nan_ok else ~np.isfinite(out)
    if bad.any():
        rows = bad.reshape(n, -1).any(axis=1)
        allowed = "finite or NaN" if nan_ok else "finite"
        raise ISVDatasetError(f"{name} must be {allowed}; rows {_first_rows(rows)} are not")
    return out


def _as_bool(name: str, value: Any, n: int) -> np.ndarray:
    arr = _numeric(name, value, "biuf")
    _check_shape(name, arr, n, (n,), "(n,)")
    if arr.dtype.kind != "b":
        bad = ~((arr == 0) | (arr == 1))
        if bad.any():
            raise ISVDatasetError(
                f"{name} must be boolean (True/False or 0/1); rows {_first_rows(bad)} are not"
            )
    return _frozen(arr, np.bool_)


def _as_step(name: str, value: Any, n: int, none: str = "no contact") -> np.ndarray:
    arr = _numeric(name, value, "iuf")
    _check_shape(name, arr, n, (n,), "(n,)")
    if arr.dtype.kind == "f":
        bad = ~np.isfinite(arr) | (arr != np.trunc(arr))
        if bad.any():
            raise ISVDatasetError(f"{name} must be integer-valued; rows {_first_rows(bad)} are not")
    bad = arr < -1
    if bad.any():
        raise ISVDatasetError(
            f"{name} must be >= -1 (-1 meaning {none}); rows {_first_rows(bad)} are below"
        )
    # Refused rather than wrapped: uint64 above 2**63 - 1 would turn negative, a float beyond it
    # into anything.
    bad = arr >= 2.0**63 if arr.dtype.kind == "f" else arr > _INT64_MAX
    if bad.any():
        raise ISVDatasetError(
            f"{name} must fit int64 (at most {_INT64_MAX}); rows {_first_rows(bad)} do not"
        )
    return _frozen(arr, np.int64)


def _normalised_metadata(metadata: Any, angles_field: str, n_joints: int) -> dict[str, Any]:
    """Check ``metadata`` for a dataset whose ``angles_field`` has ``n_joints`` columns and
    return it as it will read back from a file.

    Passing it through JSON both proves it serialisable and turns tuples into lists, so an
    in-memory dataset compares equal to its saved-and-loaded copy.
    """
    if not isinstance(metadata, dict):
        raise ISVDatasetError(f"metadata must be a dict, got {type(metadata).__name__}")
    try:
        # allow_nan=False: NaN/Infinity are not JSON and NaN would break metadata equality.
        text = json.dumps(metadata, allow_nan=False)
    except (TypeError, ValueError, RecursionError) as exc:
        raise ISVDatasetError(
            f"metadata must be JSON-serialisable (dicts, lists, str, finite numbers, bool, "
            f"None) and not nested too deeply: {exc!r}"
        ) from exc
    out = json.loads(text)
    arm = out.get("arm")
    if not isinstance(arm, dict):
        raise ISVDatasetError(
            'metadata must contain "arm", the arm description dict'
            + ("" if arm is None else f", got {type(arm).__name__}")
        )
    if "n_joints" in arm and arm["n_joints"] != n_joints:
        raise ISVDatasetError(
            f'metadata["arm"]["n_joints"] is {arm["n_joints"]!r} but {angles_field} '
            f"has {n_joints} columns"
        )
    try:
        spec = ArmSpec.from_dict(arm)
    except (TypeError, ValueError) as exc:  # TypeError: a key ArmSpec does not have
        raise ISVDatasetError(f'metadata["arm"] is not a valid ArmSpec description: {exc}') from exc
    if spec.n_joints != n_joints:
        raise ISVDatasetError(
            f'metadata["arm"] has {spec.n_joints} links but {angles_field} has {n_joints} columns'
        )
    return out


def _n_joints(value: Any) -> int:
    try:
        return check_int("n_joints", value)
    except ValueError as exc:
        raise ISVDatasetError(str(exc)) from None


def _read_npz(path: Path) -> dict[str, np.ndarray]:
    """Every member of the ``.npz`` archive at ``path``, read without unpickling anything.

    Raises:
        FileNotFoundError: if ``path`` does not exist.
        ISVDatasetError: naming ``path``, for a file that is no zip archive, a damaged archive
            or a member that is no plain ``.npy`` array of the size its header claims.
    """
    with open(path, "rb") as f:
        head = f.read(len(_NPY_MAGIC))
    if head == _NPY_MAGIC:
        raise ISVDatasetError(f"{path} holds a single .npy array, not an ISV dataset archive")
    if not head.startswith(b"PK"):  # every zip archive starts so
        raise ISVDatasetError(
            f"{path} is not an ISV dataset (.npz) file: it is no zip archive (text, or some "
            "other format)"
        )
    try:
        with zipfile.ZipFile(path) as archive:
            return {
                info.filename.removesuffix(".npy"): _read_member(path, archive, info)
                for info in archive.infolist()
            }
    except ISVDatasetError:
        raise
    except _READ_ERRORS as exc:
        raise ISVDatasetError(f"{path} is not a readable ISV dataset file: {exc}") from exc


def _read_member(path: Path, archive: zipfile.ZipFile, info: zipfile.ZipInfo) -> np.ndarray:
    """One ``.npy`` member, its header checked against its bytes before numpy allocates the
    array the header describes."""
    # Reading the bytes first bounds the memory by what the archive really holds, whatever
    # sizes its directory or the header claim.
    data = archive.read(info)
    buffer = io.BytesIO(data)
    version = np.lib.format.read_magic(buffer)
    if version == (1, 0):
        shape, _, dtype = np.lib.format.read_array_header_1_0(buffer)
    elif version == (2, 0):
        shape, _, dtype = np.lib.format.read_array_header_2_0(buffer)
    else:
        raise ISVDatasetError(
            f"{path}: member {info.filename!r} has .npy format version {version}; "
            "supported: (1, 0), (2, 0)"
        )
    if dtype.hasobject:
        raise ISVDatasetError(
            f"{path} is not a readable ISV dataset file: member {info.filename!r} holds pickled "
            "Python objects, which are never loaded"
        )
    held = len(data) - buffer.tell()
    claimed = math.prod(shape) * dtype.itemsize
    if min(shape, default=0) < 0 or claimed != held:
        raise ISVDatasetError(
            f"{path}: member {info.filename!r} claims shape {shape} of {dtype} "
            f"({claimed} bytes) but holds {held} bytes of data"
        )
    buffer.seek(0)
    return np.lib.format.read_array(buffer, allow_pickle=False)


T = TypeVar("T", bound="_ISVTable")


class _ISVTable:
    """What the dataset classes share: construction from rows, selection, splitting,
    concatenation, comparison and the atomic, pickle-free ``.npz`` file.

    A subclass is a frozen dataclass of the array :attr:`fields` and ``metadata`` whose
    ``__post_init__`` validates and freezes them; it names its :attr:`schema` and the field
    holding the arm's joint angles, and gives the shape of one row of every field.
    """

    #: The array fields, in schema order.
    fields: ClassVar[tuple[str, ...]]
    #: Schema name and version written to files, and the versions :meth:`load` reads.
    schema: ClassVar[str]
    schema_version: ClassVar[int]
    supported_versions: ClassVar[tuple[int, ...]]
    #: The field of joint angles, ``(n, n_joints)``.
    _joint_angles_field: ClassVar[str]
    #: The recorder of :mod:`coachgan_envs.wrappers.isv_recorder` that makes the rows.
    _recorder_name: ClassVar[str]
    metadata: dict[str, Any]

    @classmethod
    def _row_shapes(cls, n_joints: int) -> dict[str, tuple[int, ...]]:
        """The shape of one row of every field, for an arm of ``n_joints`` joints."""
        raise NotImplementedError

    # --- construction ---------------------------------------------------------------------

    @classmethod
    def from_rows(
        cls: type[T], rows: Sequence[Mapping[str, Any]], metadata: dict[str, Any], n_joints: int
    ) -> T:
        """Build a dataset from one mapping per episode.

        Args:
            rows: Mappings whose keys are exactly :attr:`fields`, holding one row each (the
                field's schema shape without the leading ``n``).
            metadata: JSON-serialisable dict holding at least ``"arm"``.
            n_joints: Joint count of the arm; fixes the width of the joint angles even when
                ``rows`` is empty.

        Raises:
            ISVDatasetError: on a missing or unexpected key, a wrongly shaped value, or any
                other schema violation.
        """
        n_joints = _n_joints(n_joints)
        row_shapes = cls._row_shapes(n_joints)
        columns: dict[str, list[np.ndarray]] = {name: [] for name in cls.fields}
        for i, row in enumerate(rows):
            if not isinstance(row, Mapping):
                raise ISVDatasetError(f"row {i} must be a mapping, got {type(row).__name__}")
            missing = [name for name in cls.fields if name not in row]
            extra = sorted(str(key) for key in row if key not in row_shapes)
            if missing or extra:
                raise ISVDatasetError(
                    f"row {i} has missing keys {missing} and unexpected keys {extra}; "
                    f"expected exactly {list(cls.fields)}"
                )
            for name, shape in row_shapes.items():
                value = _numeric(f"row {i} {name}", row[name], "biuf")
                if value.shape != shape:
                    raise ISVDatasetError(
                        f"row {i} {name} must have shape {shape}, got {value.shape}"
                    )
                columns[name].append(value)
        if not columns[cls.fields[0]]:
            return cls.empty(n_joints, metadata)
        return cls(**{name: np.stack(col) for name, col in columns.items()}, metadata=metadata)

    @classmethod
    def from_minari(cls: type[T], dataset: Any) -> T:
        """One row per episode of a Minari dataset recorded with its infos (see
        :func:`record_minari_dataset`): the rows and metadata the env's recorder
        (:class:`~coachgan_envs.wrappers.ISVRecorder` for :class:`ISVDataset`,
        :class:`~coachgan_envs.wrappers.GoalISVRecorder` for :class:`GoalISVDataset`) makes of
        the same episodes, from the ``info`` of each episode's last step and the env that
        ``recover_environment()`` makes. Unlike the recorder it keeps an episode a ``reset`` cut
        short (Minari marks it truncated).

        Args:
            dataset: a ``minari.MinariDataset``, the id of a local one or its path (see
                :func:`load_minari_dataset`).

        Raises:
            ValueError: if ``dataset`` is none of these, was recorded on an env of another
                kind, or without the infos a row needs.
        """
        from coachgan_envs.wrappers import isv_recorder  # imported here: it imports this module

        recorder = getattr(isv_recorder, cls._recorder_name)
        ds = load_minari_dataset(dataset)
        infos = minari_last_infos(ds)
        env = ds.recover_environment()
        try:
            if not recorder._check_env(env.unwrapped):
                raise ValueError(
                    f"dataset {ds.id!r} was recorded on {env.spec.id if env.spec else env}; "
                    f"{cls.__name__}.from_minari needs a dataset of a {recorder.env_name} env"
                )
            metadata, n_joints = recorder.describe(env), env.unwrapped.arm.n_joints
        finally:
            env.close()
        rows = []
        for i, info in enumerate(infos):
            try:
                rows.append(recorder.row(info, n_joints))
            except KeyError as exc:
                raise ValueError(
                    f"dataset {ds.id!r}: the last info of episode {i} has no {exc}, which a "
                    f"{cls.__name__} row needs (it has {sorted(info)}); record the dataset with "
                    "its infos (record_minari_dataset)"
                ) from None
        return cls.from_rows(rows, metadata=metadata, n_joints=n_joints)

    @classmethod
    def empty(cls: type[T], n_joints: int, metadata: dict[str, Any]) -> T:
        """A dataset with no rows for an arm with ``n_joints`` joints."""
        shapes = cls._row_shapes(_n_joints(n_joints))
        # Validation gives every field its schema dtype.
        return cls(
            **{name: np.empty((0, *shape)) for name, shape in shapes.items()}, metadata=metadata
        )

    @classmethod
    def concatenate(cls: type[T], datasets: Iterable[T]) -> T:
        """Stack the rows of ``datasets`` in order; the result keeps the first one's metadata.

        Raises:
            ISVDatasetError: if ``datasets`` is empty or they differ in ``n_joints`` or in
                ``metadata["arm"]``.
        """
        datasets = list(datasets)
        if not datasets:
            raise ISVDatasetError("concatenate needs at least one dataset")
        first = datasets[0]
        for i, ds in enumerate(datasets[1:], start=1):
            if ds.n_joints != first.n_joints:
                raise ISVDatasetError(
                    f"dataset {i} has n_joints={ds.n_joints}, dataset 0 has {first.n_joints}"
                )
            # As arms: files saved before the tool was named hold the same arm in older keys
            if ArmSpec.from_dict(ds.arm) != ArmSpec.from_dict(first.arm):
                raise ISVDatasetError(f'dataset {i} has a different metadata["arm"] than dataset 0')
        return cls(
            **{name: np.concatenate([getattr(ds, name) for ds in datasets]) for name in cls.fields},
            metadata=first.metadata,
        )

    # --- properties -----------------------------------------------------------------------

    def __len__(self) -> int:
        return getattr(self, self.fields[0]).shape[0]

    def __repr__(self) -> str:
        return f"{type(self).__name__}(n={len(self)}, n_joints={self.n_joints})"

    @property
    def n_joints(self) -> int:
        """Number of arm joints (columns of the joint angles)."""
        return getattr(self, self._joint_angles_field).shape[1]

    @property
    def arm(self) -> dict[str, Any]:
        """The arm description dict, ``metadata["arm"]``."""
        return self.metadata["arm"]

    # --- selection ------------------------------------------------------------------------

    def _take(self: T, index: slice | np.ndarray) -> T:
        return type(self)(
            **{name: getattr(self, name)[index] for name in self.fields}, metadata=self.metadata
        )

    def __getitem__(self: T, key: slice | Sequence[int] | np.ndarray) -> T:
        """Rows selected by a slice, an integer index array or a boolean mask, as a dataset.

        Raises:
            TypeError: for a scalar index (use ``ds[[i]]`` for a one-row dataset).
        """
        if isinstance(key, slice):
            return self._take(key)
        index = np.asarray(key)
        if index.ndim == 0:
            raise TypeError(
                f"{type(self).__name__} indices must be slices, integer arrays or boolean masks; "
                f"use ds[[{key!r}]] for a one-row dataset"
            )
        if index.dtype.kind == "b":
            return self.filter(index)
        if index.size == 0:  # np.asarray([]) is float64
            index = index.astype(np.intp)
        if index.ndim != 1 or index.dtype.kind not in "iu":
            raise TypeError(
                f"index arrays must be 1-D integers or booleans, got shape {index.shape} "
                f"dtype {index.dtype}"
            )
        return self._take(index)

    def filter(self: T, mask: Sequence[bool] | np.ndarray) -> T:
        """Rows where the boolean ``mask`` (length ``n``) is True.

        Raises:
            ISVDatasetError: if ``mask`` is not a boolean array of shape ``(n,)``.
        """
        mask = np.asarray(mask)
        if mask.dtype.kind != "b" or mask.shape != (len(self),):
            raise ISVDatasetError(
                f"mask must be a boolean array of shape ({len(self)},), "
                f"got dtype {mask.dtype} shape {mask.shape}"
            )
        return self._take(mask)

    def split(self: T, val_fraction: float = 0.2, seed: int = 0) -> tuple[T, T]:
        """Split into disjoint ``(train, val)`` datasets that together hold every row.

        ``val`` gets ``round(n * val_fraction)`` rows drawn by a permutation seeded with
        ``seed``, clipped so that both parts keep at least one row when ``n >= 2``. Each part
        keeps the original row order.

        Raises:
            ValueError: if ``val_fraction`` is not in the open interval (0, 1).
        """
        if not 0.0 < val_fraction < 1.0:
            raise ValueError(f"val_fraction must be in (0, 1), got {val_fraction!r}")
        n = len(self)
        n_val = min(max(round(n * val_fraction), 1), n - 1) if n >= 2 else 0
        perm = np.random.default_rng(seed).permutation(n)
        return self._take(np.sort(perm[n_val:])), self._take(np.sort(perm[:n_val]))

    # --- comparison -----------------------------------------------------------------------

    def equals(self, other: object) -> bool:
        """Whether ``other`` is a dataset with identical arrays (NaN equal to NaN) and metadata."""
        if not isinstance(other, type(self)) or self.metadata != other.metadata:
            return False
        for name in self.fields:
            a, b = getattr(self, name), getattr(other, name)
            if a.dtype != b.dtype or not np.array_equal(a, b, equal_nan=a.dtype.kind == "f"):
                return False
        return True

    # --- files ----------------------------------------------------------------------------

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the dataset atomically to one ``.npz`` file.

        The file is written to a temporary file in the target directory, synced and then
        renamed over ``path`` (:func:`~coachgan_envs.atomic.atomic_write`), so readers see
        either the old file or the complete new one. The temporary file is named
        ``.<name>.<host>.<pid>.<random>.tmp.npz`` (``<name>`` the target's file name, ``<pid>``
        the writing process); a process killed mid-save (SIGKILL, SIGTERM) leaves it behind,
        and the next save to ``path`` on the same host removes those of processes no longer
        alive.

        Args:
            path: Target file. ``.npz`` is appended when the name does not end in it; parent
                directories are created.

        Returns:
            The path actually written.
        """
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        meta = {
            "schema": self.schema,
            "version": self.schema_version,
            "metadata": self.metadata,
            "fields": list(self.fields),
        }
        arrays = {name: getattr(self, name) for name in self.fields}
        arrays[_META_KEY] = np.array(json.dumps(meta))
        with atomic_write(path) as f:
            np.savez(f, **arrays)
        return path

    @classmethod
    def load(cls: type[T], path: str | os.PathLike[str]) -> T:
        """Read a dataset written by :meth:`save`, checking its schema and every array.

        Raises:
            FileNotFoundError: if ``path`` does not exist.
            ISVDatasetError: if the file is damaged, is no dataset of this schema, has an
                unsupported schema version, lacks or has extra fields, or holds invalid data.
        """
        path = Path(path)
        contents = _read_npz(path)
        meta_arr = contents.pop(_META_KEY, None)
        if meta_arr is None:
            raise ISVDatasetError(f"{path} has no {_META_KEY} entry, so it is no ISV dataset")
        if meta_arr.ndim != 0 or meta_arr.dtype.kind != "U":
            raise ISVDatasetError(
                f"{path}: {_META_KEY} must be a 0-d unicode string, got dtype {meta_arr.dtype} "
                f"shape {meta_arr.shape}"
            )
        try:
            meta = json.loads(meta_arr.item())
        except ValueError as exc:
            raise ISVDatasetError(f"{path}: {_META_KEY} is not valid JSON: {exc}") from exc
        except RecursionError:
            raise ISVDatasetError(
                f"{path}: {_META_KEY} is nested too deeply to be a dataset description"
            ) from None
        if not isinstance(meta, dict):
            raise ISVDatasetError(f"{path}: {_META_KEY} must be a JSON object")
        if meta.get("schema") != cls.schema:
            raise ISVDatasetError(
                f"{path} has schema {meta.get('schema')!r}, expected {cls.schema!r}"
            )
        version = meta.get("version")
        if type(version) is not int or version not in cls.supported_versions:
            raise ISVDatasetError(
                f"{path} has schema version {version!r}; supported versions: "
                f"{', '.join(map(str, cls.supported_versions))}"
            )
        missing = [name for name in cls.fields if name not in contents]
        extra = sorted(name for name in contents if name not in cls.fields)
        if missing or extra:
            raise ISVDatasetError(
                f"{path} has missing fields {missing} and unexpected fields {extra}; "
                f"expected exactly {list(cls.fields)}"
            )
        if meta.get("fields") != list(cls.fields):
            raise ISVDatasetError(
                f"{path}: {_META_KEY} lists fields {meta.get('fields')!r}, "
                f"expected {list(cls.fields)}"
            )
        if "metadata" not in meta:
            raise ISVDatasetError(f"{path}: {_META_KEY} has no metadata")
        try:
            return cls(**contents, metadata=meta["metadata"])
        except ISVDatasetError as exc:
            raise ISVDatasetError(f"{path}: {exc}") from exc


@dataclass(frozen=True, eq=False, repr=False)
class ISVDataset(_ISVTable):
    """An immutable, validated table of Tennis2D ISV rows (schema ``coachgan.isv``, see the
    module docstring).

    Arrays are converted to the schema dtypes and stored as read-only copies. ``metadata`` is
    stored as its JSON round trip (tuples become lists, keys become strings).

    Raises:
        ISVDatasetError: if any field breaks the schema.
    """

    condition: np.ndarray
    bat_position: np.ndarray
    rebound_velocity: np.ndarray
    wall_impact_height: np.ndarray
    contact_joint_angles: np.ndarray
    contact_step: np.ndarray
    intercepted: np.ndarray
    success: np.ndarray
    metadata: dict[str, Any]

    fields: ClassVar[tuple[str, ...]] = (
        "condition",
        "bat_position",
        "rebound_velocity",
        "wall_impact_height",
        "contact_joint_angles",
        "contact_step",
        "intercepted",
        "success",
    )
    schema: ClassVar[str] = SCHEMA
    schema_version: ClassVar[int] = SCHEMA_VERSION
    supported_versions: ClassVar[tuple[int, ...]] = SUPPORTED_VERSIONS
    _joint_angles_field: ClassVar[str] = "contact_joint_angles"
    _recorder_name: ClassVar[str] = "ISVRecorder"

    def __post_init__(self) -> None:
        condition = _numeric("condition", self.condition, "iuf")
        if condition.ndim != 2 or condition.shape[1] != len(CONDITION_NAMES):
            raise ISVDatasetError(
                f"condition must have shape (n, {len(CONDITION_NAMES)}) with columns "
                f"{CONDITION_NAMES}, got {condition.shape}"
            )
        n = condition.shape[0]
        angles = _numeric("contact_joint_angles", self.contact_joint_angles, "iuf")
        if angles.ndim != 2 or angles.shape[0] != n or angles.shape[1] < 1:
            raise ISVDatasetError(
                f"contact_joint_angles must have shape (n, k) with n={n} rows and k >= 1 "
                f"joints, got {angles.shape}"
            )

        arrays = {"condition": _as_float("condition", condition, n, condition.shape, "(n, 5)")}
        # NaN marks a missing bat contact or wall impact.
        for name, shape, text in (
            ("bat_position", (n, 2), "(n, 2)"),
            ("rebound_velocity", (n, 2), "(n, 2)"),
            ("wall_impact_height", (n,), "(n,)"),
            ("contact_joint_angles", angles.shape, "(n, k)"),
        ):
            arrays[name] = _as_float(name, getattr(self, name), n, shape, text, nan_ok=True)
        arrays["contact_step"] = _as_step("contact_step", self.contact_step, n)
        arrays["intercepted"] = _as_bool("intercepted", self.intercepted, n)
        arrays["success"] = _as_bool("success", self.success, n)
        bad = arrays["success"] & ~arrays["intercepted"]
        if bad.any():
            raise ISVDatasetError(
                f"success requires intercepted; rows {_first_rows(bad)} have success=True "
                "and intercepted=False"
            )

        metadata = _normalised_metadata(self.metadata, self._joint_angles_field, angles.shape[1])
        for name, arr in arrays.items():
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "metadata", metadata)

    @classmethod
    def _row_shapes(cls, n_joints: int) -> dict[str, tuple[int, ...]]:
        return {
            "condition": (len(CONDITION_NAMES),),
            "bat_position": (2,),
            "rebound_velocity": (2,),
            "wall_impact_height": (),
            "contact_joint_angles": (n_joints,),
            "contact_step": (),
            "intercepted": (),
            "success": (),
        }

    # --- selection and statistics ---------------------------------------------------------

    def successful(self) -> ISVDataset:
        """Rows whose episode succeeded."""
        return self._take(self.success)

    def intercepted_only(self) -> ISVDataset:
        """Rows whose ball was intercepted by the bat."""
        return self._take(self.intercepted)

    def summary(self) -> dict[str, float | int]:
        """Headline numbers of the dataset.

        Returns:
            ``n`` rows, ``n_intercepted``, ``n_success``, ``intercept_rate``, ``success_rate``
            (NaN when empty) and ``mean_abs_height_error``, the mean of
            ``|wall_impact_height - target_height|`` over successful rows (NaN if none).
        """
        n = len(self)
        n_intercepted = int(self.intercepted.sum())
        n_success = int(self.success.sum())
        if n_success:
            errors = self.wall_impact_height[self.success] - self.condition[self.success, 4]
            height_error = float(np.mean(np.abs(errors)))
        else:
            height_error = float("nan")
        return {
            "n": n,
            "n_intercepted": n_intercepted,
            "n_success": n_success,
            "intercept_rate": n_intercepted / n if n else float("nan"),
            "success_rate": n_success / n if n else float("nan"),
            "mean_abs_height_error": height_error,
        }


@dataclass(frozen=True, eq=False, repr=False)
class GoalISVDataset(_ISVTable):
    """An immutable, validated table of goal-reaching episodes (schema ``coachgan.goal_isv``,
    see the module docstring): the goal, whether and when the fingertip first came within
    ``metadata["distance_threshold"]`` of it, the fingertip position and joint angles after
    that step, and where the fingertip and joints ended the episode.

    Arrays are converted to the schema dtypes and stored as read-only copies. ``metadata`` is
    stored as its JSON round trip.

    Raises:
        ISVDatasetError: if any field breaks the schema, or a row's ``goal_reached``,
            ``goal_step`` and ISV disagree (reached rows need a step >= 1 and a finite ISV,
            other rows a step of -1).
    """

    condition: np.ndarray
    fingertip_at_goal: np.ndarray
    goal_joint_angles: np.ndarray
    goal_step: np.ndarray
    goal_reached: np.ndarray
    final_fingertip: np.ndarray
    final_joint_angles: np.ndarray
    metadata: dict[str, Any]

    fields: ClassVar[tuple[str, ...]] = (
        "condition",
        "fingertip_at_goal",
        "goal_joint_angles",
        "goal_step",
        "goal_reached",
        "final_fingertip",
        "final_joint_angles",
    )
    schema: ClassVar[str] = GOAL_SCHEMA
    schema_version: ClassVar[int] = GOAL_SCHEMA_VERSION
    supported_versions: ClassVar[tuple[int, ...]] = GOAL_SUPPORTED_VERSIONS
    _joint_angles_field: ClassVar[str] = "goal_joint_angles"
    _recorder_name: ClassVar[str] = "GoalISVRecorder"

    def __post_init__(self) -> None:
        condition = _numeric("condition", self.condition, "iuf")
        if condition.ndim != 2 or condition.shape[1] != 2:
            raise ISVDatasetError(
                f"condition must have shape (n, 2) (goal x, y), got {condition.shape}"
            )
        n = condition.shape[0]
        angles = _numeric("goal_joint_angles", self.goal_joint_angles, "iuf")
        if angles.ndim != 2 or angles.shape[0] != n or angles.shape[1] < 1:
            raise ISVDatasetError(
                f"goal_joint_angles must have shape (n, k) with n={n} rows and k >= 1 joints, "
                f"got {angles.shape}"
            )
        k = angles.shape[1]
        # NaN marks the ISV of a goal never reached; the consistency check below pins it down.
        arrays = {
            name: _as_float(name, getattr(self, name), n, shape, text, nan_ok=nan_ok)
            for name, shape, text, nan_ok in (
                ("condition", (n, 2), "(n, 2)", False),
                ("fingertip_at_goal", (n, 2), "(n, 2)", True),
                ("goal_joint_angles", (n, k), "(n, k)", True),
                ("final_fingertip", (n, 2), "(n, 2)", False),
                ("final_joint_angles", (n, k), f"(n, k) with k={k}", False),
            )
        }
        arrays["goal_step"] = _as_step("goal_step", self.goal_step, n, none="never reached")
        arrays["goal_reached"] = _as_bool("goal_reached", self.goal_reached, n)
        reached = arrays["goal_reached"]
        bad = reached != (arrays["goal_step"] >= 1)
        if bad.any():
            raise ISVDatasetError(
                "goal_step must be >= 1 where goal_reached and -1 elsewhere; rows "
                f"{_first_rows(bad)} disagree"
            )
        isv = np.concatenate([arrays["fingertip_at_goal"], arrays["goal_joint_angles"]], axis=1)
        bad = reached & ~np.isfinite(isv).all(axis=1)
        if bad.any():
            raise ISVDatasetError(
                "fingertip_at_goal and goal_joint_angles must be finite where goal_reached; "
                f"rows {_first_rows(bad)} are not"
            )

        metadata = _normalised_metadata(self.metadata, self._joint_angles_field, k)
        threshold = metadata.get("distance_threshold")
        if isinstance(threshold, bool) or not isinstance(threshold, int | float) or threshold <= 0:
            raise ISVDatasetError(
                'metadata must contain "distance_threshold", the goal radius in metres (> 0), '
                f"got {threshold!r}"
            )
        for name, arr in arrays.items():
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "metadata", metadata)

    @classmethod
    def _row_shapes(cls, n_joints: int) -> dict[str, tuple[int, ...]]:
        return {
            "condition": (2,),
            "fingertip_at_goal": (2,),
            "goal_joint_angles": (n_joints,),
            "goal_step": (),
            "goal_reached": (),
            "final_fingertip": (2,),
            "final_joint_angles": (n_joints,),
        }

    @property
    def distance_threshold(self) -> float:
        """The goal radius in metres, ``metadata["distance_threshold"]``."""
        return float(self.metadata["distance_threshold"])

    @property
    def final_distance(self) -> np.ndarray:
        """``(n,)`` distance in metres from the final fingertip to the goal."""
        return np.linalg.norm(self.final_fingertip - self.condition, axis=1)

    @property
    def final_success(self) -> np.ndarray:
        """``(n,)`` whether the episode ended with the fingertip within the goal radius."""
        return self.final_distance <= self.distance_threshold

    def reached_only(self) -> GoalISVDataset:
        """Rows whose goal was reached at some step."""
        return self._take(self.goal_reached)

    def ended_at_goal(self) -> GoalISVDataset:
        """Rows whose episode ended with the fingertip within the goal radius."""
        return self._take(self.final_success)

    def summary(self) -> dict[str, float | int]:
        """Headline numbers of the dataset.

        Returns:
            ``n`` rows, ``n_reached``, ``reach_rate`` (goal reached at some step),
            ``final_success_rate`` (within the radius after the last step) and
            ``mean_goal_step`` over the reached rows (NaN when there are none, the rates NaN
            when the dataset is empty).
        """
        n, n_reached = len(self), int(self.goal_reached.sum())
        final = int(self.final_success.sum())
        return {
            "n": n,
            "n_reached": n_reached,
            "reach_rate": n_reached / n if n else float("nan"),
            "final_success_rate": final / n if n else float("nan"),
            "mean_goal_step": float(self.goal_step[self.goal_reached].mean())
            if n_reached
            else float("nan"),
        }


# --- Minari -----------------------------------------------------------------------------------

_MINARI_INSTALL = 'pip install "coachgan[minari]"'


def _import_minari(what: str) -> Any:
    try:
        import minari
    except ImportError as exc:
        raise ImportError(f"{what} needs minari: {_MINARI_INSTALL}") from exc
    return minari


def is_minari_dataset(obj: Any) -> bool:
    """Whether ``obj`` is a ``minari.MinariDataset`` (without importing minari: an object can
    only be one once minari is imported)."""
    minari = sys.modules.get("minari")
    return minari is not None and isinstance(obj, minari.MinariDataset)


def load_minari_dataset(dataset: Any, argument: str = "dataset") -> MinariDataset:
    """A Minari dataset given as itself, as the id of a local dataset (one under
    ``MINARI_DATASETS_PATH``, by default ``~/.minari/datasets``) or as the path of its directory
    (the one ``data/`` is in, or ``data/`` itself).

    Args:
        dataset: a ``minari.MinariDataset``, a dataset id or a path.
        argument: the name ``dataset`` has for the caller, in error messages.

    Raises:
        ImportError: if minari is not installed (``pip install "coachgan[minari]"``).
        ValueError: if ``dataset`` is none of these.
    """
    minari = _import_minari(f"reading {argument} as a Minari dataset")
    if isinstance(dataset, minari.MinariDataset):
        return dataset
    allowed = (
        "a minari.MinariDataset, the id of a local Minari dataset or the path of a dataset's "
        "directory"
    )
    if isinstance(dataset, str | os.PathLike):
        path = Path(dataset)
        if path.is_dir():
            data = path / "data" if (path / "data").is_dir() else path
            if not (data / "metadata.json").is_file():
                raise ValueError(
                    f"{argument} {str(path)!r} is a directory without a Minari dataset in it "
                    f"(no metadata.json in {data}); {argument} must be {allowed}"
                )
            return minari.MinariDataset(data)
        if isinstance(dataset, str):
            try:
                return minari.load_dataset(dataset)
            except (FileNotFoundError, ValueError):  # not there, or a malformed id
                local = sorted(minari.list_local_datasets())
                raise ValueError(
                    f"{argument} {dataset!r} is neither a directory nor the id of a local "
                    f"Minari dataset (local ids: {local[:10]}{' ...' if len(local) > 10 else ''});"
                    f" {argument} must be {allowed}"
                ) from None
        raise ValueError(f"{argument} {str(path)!r} is no directory; it must be {allowed}")
    raise ValueError(f"{argument} must be {allowed}, got {type(dataset).__name__}")


def _decoded(value: Any) -> Any:
    # HDF5 gives strings back as bytes.
    return value.decode() if isinstance(value, bytes) else value


def _last(infos: Mapping[str, Any]) -> dict[str, Any]:
    return {
        key: _last(value) if isinstance(value, Mapping) else _decoded(value[-1])
        for key, value in infos.items()
    }


def minari_last_infos(dataset: Any, argument: str = "dataset") -> list[dict[str, Any]]:
    """The ``info`` of the last step of every episode of a Minari dataset recorded with its
    infos, in episode order (numbers as numpy scalars, strings as ``str``).

    Args:
        dataset: a ``minari.MinariDataset``, the id of a local one or its path
            (:func:`load_minari_dataset`).
        argument: the name ``dataset`` has for the caller, in error messages.

    Raises:
        ValueError: if ``dataset`` is none of these, or holds an episode without infos (it was
            recorded without ``record_infos=True``).
    """
    ds = load_minari_dataset(dataset, argument)
    infos = []
    for episode in ds.iterate_episodes():
        if not episode.infos:
            raise ValueError(
                f"{argument} {ds.id!r} holds no infos (episode {episode.id}); it must be recorded "
                "with DataCollector(FixedInfoKeys(env), record_infos=True), as "
                "record_minari_dataset does"
            )
        infos.append(_last(episode.infos))
    return infos


def _flat_observations(space: Any, observations: Any, argument: str) -> np.ndarray:
    from gymnasium import spaces

    if isinstance(space, spaces.Box):
        observations = np.asarray(observations)
        return observations.reshape(len(observations), -1)
    if isinstance(space, spaces.Dict):  # the order of gymnasium's FlattenObservation
        return np.concatenate(
            [_flat_observations(s, observations[k], argument) for k, s in space.spaces.items()],
            axis=1,
        )
    raise ValueError(
        f"{argument} must have Box observations or a Dict of them, got {type(space).__name__}"
    )


def minari_observations(dataset: Any, argument: str = "dataset") -> np.ndarray:
    """Every observation of every episode of a Minari dataset (each episode's reset
    observation and the observation after each step), stacked into one ``(n, obs_dim)`` array;
    a ``Dict`` observation is flattened as ``gymnasium.wrappers.FlattenObservation`` flattens it.

    Args:
        dataset: a ``minari.MinariDataset``, the id of a local one or its path
            (:func:`load_minari_dataset`).
        argument: the name ``dataset`` has for the caller, in error messages.

    Raises:
        ValueError: if ``dataset`` is none of these, or its observations are not Box or a Dict
            of Boxes.
    """
    ds = load_minari_dataset(dataset, argument)
    space = ds.observation_space
    episodes = [
        _flat_observations(space, episode.observations, argument)
        for episode in ds.iterate_episodes()
    ]
    if not episodes:
        from gymnasium.spaces import flatdim

        return np.empty((0, flatdim(space)))
    return np.concatenate(episodes)


def record_minari_dataset(
    dataset_id: str,
    env_id: str,
    policy: Any,
    n_episodes: int,
    env_kwargs: Mapping[str, Any] | None = None,
    seed: int = 0,
    **create_dataset_kwargs: Any,
) -> MinariDataset:
    """Play ``n_episodes`` episodes of ``gym.make(env_id, **env_kwargs)`` with ``policy`` and
    write them, with every step's ``info``, as the local Minari dataset ``dataset_id``.

    The env is wrapped in :class:`~coachgan_envs.wrappers.FixedInfoKeys`, so that every
    ``info`` of an episode has the same keys (Minari's ``DataCollector(record_infos=True)``
    needs that), then in the ``DataCollector``. The dataset's ``recover_environment()`` makes
    ``env_id`` with ``env_kwargs`` again (JSON turns their tuples into lists), wrapped in
    ``FixedInfoKeys``; :meth:`ISVDataset.from_minari` and :meth:`GoalISVDataset.from_minari`
    read the ISV back, ``ModelBasedDDPG(demonstrations=...)`` the observations.

    Args:
        dataset_id: the Minari id, ``(namespace/)name-v(version)``, not taken yet under
            ``MINARI_DATASETS_PATH`` (by default ``~/.minari/datasets``).
        env_id: a registered id whose episodes end (a ``TimeLimit``, as every id of this
            package has, or termination).
        policy: what acts: an object with SB3's ``predict(obs, deterministic)`` (its
            deterministic action; a model trained behind ``VecNormalize`` must normalise the
            observations itself, e.g. ``coachgan_sb3.coachgan.experts.NormalizedPolicy``), or a
            function from an observation to an action.
        n_episodes: episodes to play, >= 1; episode ``i`` starts with ``reset(seed=seed + i)``,
            and Minari keeps the seed of each.
        env_kwargs: arguments of ``gym.make`` (``None``: none).
        seed: the seed of the first episode.
        create_dataset_kwargs: go to ``DataCollector.create_dataset`` (``algorithm_name``,
            ``author``, ``description``, ...).

    Raises:
        ImportError: if minari is not installed (``pip install "coachgan[minari]"``).
        ValueError: if ``policy`` can neither predict nor be called.
    """
    import gymnasium as gym

    from coachgan_envs.wrappers.fixed_info import FixedInfoKeys

    minari = _import_minari("record_minari_dataset")
    check_int("n_episodes", n_episodes)
    if callable(getattr(policy, "predict", None)):

        def act(obs: Any) -> Any:
            return policy.predict(obs, deterministic=True)[0]

    elif callable(policy):
        act = policy
    else:
        raise ValueError(
            "policy must have a predict(obs, deterministic) method or be a function of the "
            f"observation, got {policy!r}"
        )
    env = gym.make(env_id, **dict(env_kwargs or {}))
    collector = minari.DataCollector(FixedInfoKeys(env), record_infos=True)
    try:
        for episode in range(n_episodes):
            obs, _ = collector.reset(seed=seed + episode)
            done = False
            while not done:
                obs, _, terminated, truncated, _ = collector.step(act(obs))
                done = terminated or truncated
        return collector.create_dataset(dataset_id, **create_dataset_kwargs)
    finally:
        collector.close()  # and the env; removes the collector's temporary folder
