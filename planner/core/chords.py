"""The pieces of a swept path: chords between marks along it, as FCL capsules.

A path (the vehicle's reference point, sampled every 0.1 s) is cut at marks
about a chord's arc apart (:func:`checkpoints`); each piece becomes a capsule
around its chord whose radius is the clearance plus the largest distance of
the piece's own samples from the chord and a sagitta bound for the arc between
two samples (:func:`chord_deviation`), so a capsule contains every point of
the piece's arc grown by the clearance (:class:`Chords`).
:class:`rksp.planner.core.validity.ValidityChecker` asks FCL whether they touch.
"""

from __future__ import annotations

from dataclasses import dataclass

import fcl
import numpy as np

#: chord of the fine swept-path check (m)
CHORD = 0.8
#: chord of the coarse first pass (m)
COARSE_CHORD = 6.0
#: radius (m) bounding the curvature between two consecutive samples (0.1 s apart)
MIN_TURN_RADIUS = 2.0


def chord_frames(starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lengths (m) and rotations (quaternions w, x, y, z) of the chords from
    ``starts[i]`` to ``ends[i]``, for FCL capsules along them.

    An FCL capsule's axis is its local z; the quaternion ``(1 + z.u, z x u)``
    (normalised) turns z onto the chord direction ``u``.
    """
    axis = ends - starts
    length = np.maximum(np.linalg.norm(axis, axis=1), 1e-9)
    u = axis / length[:, None]
    quaternion = np.column_stack([1.0 + u[:, 2], -u[:, 1], u[:, 0], np.zeros(len(u))])
    flipped = quaternion[:, 0] < 1e-9
    quaternion[flipped] = [0.0, 1.0, 0.0, 0.0]
    quaternion /= np.linalg.norm(quaternion, axis=1)[:, None]
    return length, quaternion


@dataclass(frozen=True)
class Chords:
    """The swept capsules of a path's pieces between marks, as arrays (centre, rotation,
    length, radius: :func:`chord_frames`), each FCL object made only when
    it is asked for: a check stops at the first piece that touches an obstacle, and on
    a large map making every piece's object first was a fifth of an edge's check."""

    centres: np.ndarray
    quaternions: np.ndarray
    lengths: np.ndarray
    radii: np.ndarray

    @classmethod
    def of(cls, positions: np.ndarray, marks: np.ndarray, radius: float) -> Chords:
        """The pieces of ``positions`` between consecutive ``marks``, each a capsule of
        ``radius`` plus its samples' deviation from the chord (m)."""
        starts, ends = positions[marks[:-1]], positions[marks[1:]]
        lengths, quaternions = chord_frames(starts, ends)
        return cls(0.5 * (starts + ends), quaternions, lengths,
                   radius + chord_deviation(positions, marks))

    def capsule(self, k: int) -> fcl.CollisionObject:
        """The FCL capsule of piece ``k``."""
        return fcl.CollisionObject(fcl.Capsule(max(float(self.radii[k]), 1e-9),
                                               float(self.lengths[k])),
                                   fcl.Transform(self.quaternions[k], self.centres[k]))



def checkpoints(positions: np.ndarray, chord: float) -> np.ndarray:
    """Indices along a path splitting it into pieces of about ``chord`` metres of arc
    (always the first and last index)."""
    steps = np.linalg.norm(np.diff(positions, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    cuts = np.searchsorted(arc, np.arange(chord, arc[-1], chord), side="right") - 1
    marks = np.concatenate([[0], cuts, [len(positions) - 1]])   # sorted already
    return marks[np.concatenate([[True], marks[1:] != marks[:-1]])]


def chord_deviation(positions: np.ndarray, marks: np.ndarray) -> np.ndarray:
    """Largest distance (m) of the samples between consecutive marks from their chord,
    plus the sagitta bound of the arc between two samples (a mark's own sample counts
    with the piece it starts, the last one with the last piece)."""
    first = int(marks[0])
    points = positions[first:int(marks[-1]) + 1]
    segment = np.append(np.repeat(np.arange(len(marks) - 1), np.diff(marks)), len(marks) - 2)
    a, b = positions[marks[segment]], positions[marks[segment + 1]]
    chord = b - a
    length2 = np.maximum((chord * chord).sum(axis=1), 1e-18)
    along = np.clip(((points - a) * chord).sum(axis=1) / length2, 0.0, 1.0)
    distance = np.linalg.norm(points - a - along[:, None] * chord, axis=1)
    out = np.maximum.reduceat(distance, marks[:-1] - first)
    step = float(np.linalg.norm(np.diff(points, axis=0), axis=1).max())
    return out + step**2 / (8.0 * MIN_TURN_RADIUS)
