"""moorchain: dynamics of mooring chains of inextensible links by power series in time.

The Python face of the ``chain`` solver (a Rust extension built by maturin):

* :class:`Scene`: a scene file (TOML, the ``chain`` command's format) or a MoorDyn v2
  input file's line, with dotted-key overrides; :meth:`Scene.run` runs it as
  ``chain run`` does and returns numpy arrays equal to the command's files to the last
  bit;
* :class:`Line`: a line (or the lines of a MoorDyn file) coupled to a host, step by step,
  in the C ABI's convention: three numbers per coupled point, z up (a TOML scene's plane
  is x-z), the returned force the line's force on the coupled points;
* :func:`catenary`: the continuous inextensible catenary in MoorPy's order and signs, and
  :func:`catenary_links`: the discrete statics of N links.

The GIL is released while a run or a step computes. A bad scene raises ``ValueError``
with the command's one-line message; a run that fails part-way raises :class:`RunError`
(a ``RuntimeError``) carrying the rows computed up to the failure.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Union

import numpy as np

from . import _moorchain
from ._moorchain import catenary, catenary_links

__version__ = _moorchain.__version__

__all__ = [
    "Scene",
    "Result",
    "RunError",
    "Line",
    "catenary",
    "catenary_links",
]


@dataclass
class Result:
    """What a run wrote, as arrays (the columns of the ``chain run`` files).

    ``t`` (n,), ``nodes`` (n, N+1, 2) and ``forces`` (n, N+1, 2) (the pin forces (H, V),
    the seed's convention, as in ``forces.csv``); for a scene in space (its ends have z)
    ``nodes`` (n, N+1, 3) with x, y, z and ``forces`` (n, N+1, 3) with Fx, Fy, Fz; with a seabed ``reactions`` (n, N+1),
    with slack links ``tensions`` (n, N) and ``slack`` (n, N) (0/1 per link), otherwise
    None; ``events``: one dict per event with the columns of ``events.csv``; ``summary``:
    the dict of ``summary.json``.
    """

    t: np.ndarray
    nodes: np.ndarray
    forces: np.ndarray
    events: List[Dict[str, Any]]
    summary: Dict[str, Any]
    tensions: Optional[np.ndarray] = None
    reactions: Optional[np.ndarray] = None
    slack: Optional[np.ndarray] = None
    completed: bool = True
    error: Optional[str] = None


class RunError(RuntimeError):
    """A run that failed part-way; ``result`` holds the rows computed up to the failure."""

    def __init__(self, message: str, result: Result):
        super().__init__(message)
        self.result = result


class Scene:
    """A validated scene. Build it with :meth:`from_toml`, :meth:`from_str` or
    :meth:`from_moordyn`; change keys with :meth:`with_`."""

    def __init__(self, inner: "_moorchain._Scene"):
        self._inner = inner

    @staticmethod
    def from_toml(path: Union[str, os.PathLike]) -> "Scene":
        """The scene file at ``path`` (TOML). ``ValueError`` with the command's message if
        it is not a valid scene."""
        return Scene(_moorchain._Scene.from_toml(os.fspath(path)))

    @staticmethod
    def from_str(text: str) -> "Scene":
        """The scene in ``text`` (TOML)."""
        return Scene(_moorchain._Scene.from_str(text))

    @staticmethod
    def from_moordyn(path: Union[str, os.PathLike], line: int = 1) -> "Scene":
        """The scene of the chain of lines holding MoorDyn line ``line`` of the MoorDyn v2
        input file at ``path``, as ``chain import-moordyn`` writes it (its coupled point held
        where the file puts it)."""
        return Scene(_moorchain._Scene.from_moordyn(os.fspath(path), int(line)))

    def with_(self, overrides: Optional[Dict[str, Any]] = None, **keys: Any) -> "Scene":
        """The scene with keys changed, by dotted path: ``scene.with_({"chain.links": 40,
        "right.y": "20 + 3*cos(1.1*t)"})`` or ``scene.with_(**{"chain.links": 40})``;
        ``"segments.1.length"`` is the second ``[[segments]]``'s length. The result is
        validated as a scene file is: ``ValueError`` naming the key otherwise."""
        items = dict(overrides or {})
        items.update(keys)
        return Scene(self._inner.with_overrides(list(items.items())))

    @property
    def text(self) -> str:
        """The scene's TOML text."""
        return self._inner.text

    @property
    def name(self) -> str:
        """The file it came from (``<string>`` for :meth:`from_str`)."""
        return self._inner.name

    def run(
        self,
        duration: Optional[float] = None,
        out: Optional[Union[str, os.PathLike]] = None,
    ) -> Result:
        """Runs the scene as ``chain run`` does (for ``duration`` seconds instead of its
        ``output.duration`` when given) and returns its :class:`Result`. With ``out`` the
        command's files are written there too. A failed run raises :class:`RunError`."""
        raw = self._inner.run(duration, None if out is None else os.fspath(out))
        result = Result(
            t=raw["t"],
            nodes=raw["nodes"],
            forces=raw["forces"],
            events=raw["events"],
            summary=json.loads(raw["summary"]),
            tensions=raw.get("tensions"),
            reactions=raw.get("reactions"),
            slack=raw.get("slack"),
            completed=raw["completed"],
            error=raw["error"],
        )
        if not result.completed:
            raise RunError(result.error or "the run failed", result)
        return result

    def __repr__(self) -> str:
        return f"Scene({self.name!r})"


class Line:
    """A line coupled to a host (or the lines of a MoorDyn file, each chain of them with
    one coupled point), stepped by the host: the C ABI's calls with numpy arrays.

    Coordinates are three-dimensional with z up; a TOML scene's plane is its x-z plane.
    ``x``, ``xd`` (and ``xdd``) hold three numbers per coupled point."""

    def __init__(self, scene_or_path: Union[Scene, str, os.PathLike]):
        if isinstance(scene_or_path, Scene):
            text, name = scene_or_path.text, scene_or_path.name
        else:
            name = os.fspath(scene_or_path)
            with open(name, encoding="utf-8") as f:
                text = f.read()
        self._inner = _moorchain._Line(text, name)

    @property
    def coupled_points(self) -> int:
        """The number of coupled points (3 coupled degrees of freedom each)."""
        return self._inner.coupled_points

    def engine(self, line: int = 1) -> str:
        """The kernel ``line`` runs on: a generated kernel's name where one fits the line's
        links, terms and effects, else ``generic`` (the hand-written kernels)."""
        return self._inner.engine(int(line))

    def init(self, x, xd, xdd=None) -> None:
        """The static state at t = 0 with the coupled points at ``x``, moving with ``xd``
        (and accelerating with ``xdd``, which makes the first step's path quintic)."""
        self._inner.init(_vector(x), _vector(xd), None if xdd is None else _vector(xdd))

    def step(self, t: float, dt: float, x, xd, xdd=None) -> np.ndarray:
        """Advances from ``t`` to ``t + dt``, the coupled points reaching ``x``, ``xd`` (and
        ``xdd``) there; returns the force of the line(s) on each point (N). A step again
        from the last step's ``t`` repeats it (a corrector)."""
        return self._inner.step(
            float(t), float(dt), _vector(x), _vector(xd), None if xdd is None else _vector(xdd)
        )

    def checkpoint(self) -> "Checkpoint":
        """A copy of the whole state, for :meth:`restore`."""
        return Checkpoint(self._inner.checkpoint())

    def restore(self, checkpoint: "Checkpoint") -> None:
        """Goes back to ``checkpoint``: the steps after it give the same numbers, bitwise."""
        self._inner.restore(checkpoint._inner)

    def to_bytes(self) -> bytes:
        """The state as bytes (versioned; :meth:`from_bytes` of a line of the same file)."""
        return self._inner.to_bytes()

    def from_bytes(self, data: bytes) -> None:
        """Takes back a state from :meth:`to_bytes`; ``RuntimeError`` (the line unchanged)
        for a state of another version or line, or a truncated one."""
        self._inner.from_bytes(bytes(data))

    def positions(self, line: int = 1) -> np.ndarray:
        """The nodes of ``line`` (MoorDyn's numbering; 1 for a scene) at the line's time,
        (nodes, 3), m."""
        return self._inner.positions(int(line))

    def tensions(self) -> np.ndarray:
        """Per line the horizontal and vertical tension magnitudes at the fairlead and at
        the anchor, (lines, 4), N: MoorDyn's ``GetFASTtens`` layout."""
        return self._inner.tensions()


@dataclass
class Checkpoint:
    """A line's whole state (from :meth:`Line.checkpoint`)."""

    _inner: Any = field(repr=False)


def _vector(values) -> np.ndarray:
    return np.ascontiguousarray(values, dtype=np.float64).reshape(-1)
