"""Curriculum-guided HER (CHER; Fang, Zhou, Du and Zhang, "Curriculum-guided Hindsight Experience Replay",
NeurIPS 2019): the relabelled part of a minibatch is chosen from a larger pool of relabelled candidates, for
goals that are diverse and close to the desired goals, with closeness weighing more as training goes on.

Objective over a selection ``A`` of ``n`` candidates with relabelled goals ``g_i`` (the points ``V``):

    F(A) = sum_{v in V} max_{a in A} s(v, a)  +  lambda_t * sum_{a in A} p_a

- diversity, a facility-location term on the candidates' 1-nearest-neighbour graph: a selected point covers
  itself fully, ``s(v, v) = 1``, and its nearest neighbour by ``s(v, nn(v)) = exp(-d(v, nn(v))^2 /
  mean_nn_distance^2)``, 0 otherwise;
- proximity ``p_a = max_i d_i - d_a >= 0`` with ``d_a`` the distance of the relabelled goal from the
  episode's desired goal (the paper's proximity to the desired goals; the shift by ``max_i d_i`` changes no
  selection of ``n`` and keeps ``F`` monotone, so greedy selection keeps its ``1 - 1/e`` guarantee);
- ``lambda_t = lambda_0 (1 + eta)^t`` with ``t`` the number of minibatches sampled so far, ``lambda_0 = 1``
  and ``eta = 1e-4`` (the reference code's ``lambda_starter`` and ``learning_rate``);
- the pool is ``candidate_multiple = 2`` times the relabelled part (the reference selects 64 of 128).

Selection is sequential greedy, computed in vectorised rounds (:func:`greedy_selection`): a candidate's marginal
gain depends only on the coverage of itself and of the points whose nearest neighbour it is, so picks that are
not graph neighbours leave each other's gains unchanged, and a round takes the best-ranked candidates up to the
first graph neighbour of a better one. The reference instead evaluates 3 random candidates per pick in pure
Python (stochastic greedy).
Nearest neighbours are searched within chunks of ``NEIGHBOUR_CHUNK = 128`` candidates, the reference's whole
pool (ours is an i.i.d. draw, so a chunk is a random subset), which keeps the cost linear in the pool size;
in float32 on mean-centred goals, so neighbours closer than about 0.1 mm are not told apart.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = [
    "CANDIDATE_MULTIPLE",
    "PROXIMITY_GROWTH",
    "PROXIMITY_WEIGHT",
    "CurriculumSelection",
    "facility_location_objective",
    "greedy_selection",
    "nearest_neighbour_graph",
]

CANDIDATE_MULTIPLE = 2
PROXIMITY_WEIGHT = 1.0
PROXIMITY_GROWTH = 1e-4
NEIGHBOUR_CHUNK = 128
_FAR = 1e6  # coordinate of padding points, far beyond any goal (m)


def nearest_neighbour_graph(points: np.ndarray, chunk: int = NEIGHBOUR_CHUNK) -> tuple[np.ndarray, np.ndarray]:
    """Nearest neighbour (within consecutive chunks of ``chunk`` points) of each of ``points`` ``(M, d)`` and
    its similarity ``exp(-d^2 / mean_d^2)``. A point alone in its chunk is its own neighbour, similarity 1."""
    points = np.asarray(points, dtype=np.float64)
    count = len(points)
    blocks = np.full(
        (-(-count // chunk) * chunk, points.shape[1]), _FAR, dtype=np.float32
    )  # padding: never nearest
    blocks[:count] = points - points.mean(axis=0) if count else points
    blocks = blocks.reshape(-1, chunk, points.shape[1])
    norms = np.square(blocks).sum(axis=2)
    squared = norms[:, :, None] + norms[:, None, :] - 2.0 * blocks @ blocks.transpose(0, 2, 1)
    squared.reshape(len(blocks), -1)[:, :: chunk + 1] = np.inf  # a point is not its own neighbour
    nearest = np.argmin(squared, axis=2)
    distance = np.maximum(np.take_along_axis(squared, nearest[:, :, None], axis=2).ravel()[:count], 0.0)
    neighbour = (nearest + np.arange(0, len(blocks) * chunk, chunk)[:, None]).ravel()[:count]
    alone = distance > _FAR  # the only point of its chunk
    neighbour[alone] = np.flatnonzero(alone)
    distance[alone] = 0.0
    scale = np.mean(np.sqrt(distance[~alone])) ** 2 if (~alone).any() else 0.0
    similarity = np.exp(-distance / scale) if scale > 0 else np.ones(count)
    return neighbour, similarity


def facility_location_objective(
    selected: np.ndarray, neighbour: np.ndarray, similarity: np.ndarray, proximity: np.ndarray, weight: float
) -> float:
    """``F(A)`` of the module docstring for the candidate indices ``selected``."""
    chosen = np.zeros(len(neighbour), dtype=bool)
    chosen[np.asarray(selected, dtype=int)] = True
    similarity = np.asarray(similarity, dtype=np.float64)  # summed in float64, as the greedy gains are
    coverage = np.where(chosen, 1.0, np.where(chosen[neighbour], similarity, 0.0))
    return float(coverage.sum() + weight * proximity[chosen].sum())


def greedy_selection(
    neighbour: np.ndarray, similarity: np.ndarray, proximity: np.ndarray, weight: float, n: int
) -> np.ndarray:
    """Indices of ``n`` candidates chosen by sequential greedy for ``F`` (module docstring), the picks of one
    step at a time, computed in rounds. A gain depends only on the coverage of the candidate and of the points
    whose nearest neighbour it is, so picks that are not graph neighbours leave each other's gains unchanged,
    and gains only shrink. Each round ranks the remaining candidates by marginal gain (ties to the lower index,
    as ``argmax``), sets aside those with a better-ranked graph neighbour, whose gains the better-ranked picks
    lower, computes what those lowered gains are, and takes the others in rank order until one of the set-aside
    candidates would rank above the next: each pick is then sequential greedy's next, in its order (a tie
    ends the round, which is never wrong). Gains are recomputed between rounds."""
    count = len(neighbour)
    if not 0 <= n <= count:
        raise ValueError(f"cannot select {n} of {count} candidates")
    coverage = np.zeros(count)
    remaining = np.ones(count, dtype=bool)
    base = weight * np.asarray(proximity, dtype=np.float64)
    others = np.flatnonzero(neighbour != np.arange(count))  # points covered by a neighbour besides themselves
    picks: list[np.ndarray] = []
    taken = 0

    def gains_at(cover: np.ndarray) -> np.ndarray:
        spill = np.maximum(similarity[others] - cover[others], 0.0)
        return base + (1.0 - cover) + np.bincount(neighbour[others], weights=spill, minlength=count)

    def covered_by(chosen: np.ndarray, cover: np.ndarray) -> np.ndarray:
        cover = cover.copy()
        cover[chosen] = 1.0
        picked = np.zeros(count, dtype=bool)
        picked[chosen] = True
        reached = others[picked[neighbour[others]]]
        cover[reached] = np.maximum(cover[reached], similarity[reached])
        return cover

    while taken < n:
        gains = gains_at(coverage)
        candidates = np.flatnonzero(remaining)
        order = candidates[np.argsort(-gains[candidates], kind="stable")]
        rank = np.full(count, count)
        rank[order] = np.arange(len(order))
        edge = others[remaining[others] & remaining[neighbour[others]]]
        first_neighbour = np.full(count, count)  # best rank among each candidate's graph neighbours
        np.minimum.at(first_neighbour, neighbour[edge], rank[edge])
        np.minimum.at(first_neighbour, edge, rank[neighbour[edge]])
        # Candidates without a better-ranked graph neighbour change no gain of each other: taken in rank order,
        # each is sequential greedy's next pick unless a skipped one (a neighbour of an earlier pick, whose gain
        # the picks before it lowered to exactly ``lowered``) still ranks above it; the round stops there.
        free = rank[order] < first_neighbour[order]
        lowered = gains_at(covered_by(order[free], coverage))[order]
        skipped_best = np.maximum.accumulate(np.where(free, -np.inf, lowered))
        ahead = np.concatenate(([-np.inf], skipped_best[:-1]))
        overtaken = free & ~(gains[order] > ahead)
        stop = int(np.argmax(overtaken)) if overtaken.any() else len(order)
        batch = order[:stop][free[:stop]][: n - taken]
        remaining[batch] = False
        coverage = covered_by(batch, coverage)
        picks.append(batch)
        taken += len(batch)
    return np.concatenate(picks) if picks else np.zeros(0, dtype=int)


class CurriculumSelection:
    """Mixin for a :class:`~baselines.agent.strategies.FutureHerReplayBuffer` subclass (put it first in the bases):
    plug-in point (c), the relabelled part of each minibatch selected greedily for diversity and proximity
    from ``candidate_multiple`` times as many relabelled candidates; goal selection is the other base's.

    :param candidate_multiple: pool size over the relabelled part of a minibatch (an integer >= 1).
    :param proximity_weight: ``lambda_0``.
    :param proximity_growth: ``eta``, the growth of ``lambda`` per sampled minibatch.
    """

    def __init__(
        self,
        *args: Any,
        candidate_multiple: int = CANDIDATE_MULTIPLE,
        proximity_weight: float = PROXIMITY_WEIGHT,
        proximity_growth: float = PROXIMITY_GROWTH,
        **kwargs: Any,
    ) -> None:
        if not (isinstance(candidate_multiple, int) and candidate_multiple >= 1):
            raise ValueError(f"candidate_multiple must be an integer >= 1, got {candidate_multiple!r}")
        if not (proximity_weight >= 0 and proximity_growth >= 0):
            raise ValueError("proximity_weight and proximity_growth must be non-negative")
        super().__init__(*args, **kwargs)
        self.candidate_multiple = candidate_multiple
        self.proximity_weight = float(proximity_weight)
        self.proximity_growth = float(proximity_growth)
        self.selections = 0  # minibatches selected so far: the schedule's t

    def current_proximity_weight(self) -> float:
        """``lambda_t`` for the next minibatch."""
        return self.proximity_weight * (1.0 + self.proximity_growth) ** self.selections

    def _candidate_count(self, n_relabelled: int) -> int:
        return self.candidate_multiple * n_relabelled

    def _select_relabelled(
        self, goals: np.ndarray, batch_indices: np.ndarray, env_indices: np.ndarray, n: int
    ) -> np.ndarray:
        desired = self.observations["desired_goal"][batch_indices, env_indices]  # the episodes' own goals
        distance = np.linalg.norm(goals - desired, axis=1)
        neighbour, similarity = nearest_neighbour_graph(goals)
        weight = self.current_proximity_weight()
        self.selections += 1
        return greedy_selection(neighbour, similarity, distance.max(initial=0.0) - distance, weight, n)
