"""Exercise 6, the capstone: prioritised sampling from the demonstrations, the DH² paper's §6 future work.

The DH² paper ends (§6) by proposing to "employ prioritized sampling from
human demonstrations data". DDPGfD (Vecerik et al. 2017) had already
prioritised demonstrations kept in one replay buffer with the agent's; here
the demonstrations keep their own buffer, drawn with prioritised experience
replay (Schaul et al. 2016, §3.3–3.4). So far every demonstration transition is
equally likely to be drawn; here transition i is drawn with probability

    P(i) = p_i^α / Σ_k p_k^α,    p_i = |δ_i| + ε,

where δ_i is its latest TD error: the critic revisits the demonstrations it
still gets wrong, and ε keeps every one of them in play. Drawing by priority
changes the distribution the critic's loss is an expectation over, so each
drawn row's squared TD error is weighted by

    w_j = (N · P(i_j))^(−β) / mean_k (N · P(i_k))^(−β)    (the mean over the batch's B rows),

with β annealed from β₀ to 1 over training (full correction by the end).
This is proportional PER within the demonstration buffer: the agent's own rows
are drawn uniformly and weigh 1, so the weights are normalised to mean 1 and the
demonstrations keep their share of the loss (6.3 says why not PER's max).

=========  =========  ===================================================
symbol     shape      meaning
=========  =========  ===================================================
p          (N,)       priorities of the N demonstration transitions
P          (N,)       their sampling probabilities, summing to 1
indices    (B,)       the items drawn for one batch (repeats allowed)
δ          (B,)       the TD errors of those rows, ``target − Q(s, a)``
w          (B,)       the rows' importance weights, > 0, mean 1
=========  =========  ===================================================

One update with ``AlgorithmConfig.demo_sampling`` set to ``prioritized``
(``dh2_lite.rl.prioritized.PrioritizedSampler`` calls your functions, through ``impl.prioritized_functions``):

1. ``P = sampling_probabilities(p, α)`` (6.1);
2. ``indices = sample_by_priority(P, B, rng)`` (6.2), the batch's demonstration rows;
3. ``w = importance_weights(P, indices, β)`` (6.3); the critic minimises the
   mean of w_j δ_j² (the agent's own rows, drawn uniformly, weigh 1);
4. ``p = updated_priorities(p, indices, δ, ε)`` (6.4), after the update.

The project, once the grader passes: train ``dh2_bc`` with
``overrides={"demo_sampling": "prioritized"}`` and without (``dh2_lite.run.training.train``
with ``functions=implementation().training_functions``, so your code draws the
demonstrations), on the same seeds and the same budget, and say what
prioritising changed (success, the critic's loss, how often the rarest
demonstrations are drawn). The settings are ``AlgorithmConfig.priority_alpha``,
``priority_beta0``, ``priority_beta_updates`` and ``priority_eps``.
"""

from __future__ import annotations

import numpy as np


def sampling_probabilities(priorities: np.ndarray, alpha: float) -> np.ndarray:
    """Exercise 6.1: the probability of drawing each item, ``P(i) = p_i^α / Σ_k p_k^α``.

    Args:
        priorities: (N,) positive priorities p_i (|TD error| + ε).
        alpha: α ≥ 0, how strongly priorities skew the draw: 0 is uniform,
            1 proportional to p, larger sharper.

    Returns:
        (N,) float probabilities summing to 1. Raise to the power α *before*
        normalising: (p / Σp)^α does not sum to 1.
    """
    raise NotImplementedError("Exercise 6.1: sampling_probabilities is not written yet; see its docstring")


def sample_by_priority(probabilities: np.ndarray, batch_size: int, rng: np.random.Generator) -> np.ndarray:
    """Exercise 6.2: ``batch_size`` item indices drawn independently, item i with probability P(i).

    Args:
        probabilities: (N,) P(i), summing to 1 (``sampling_probabilities``).
        batch_size: B, which may exceed N: draw *with* replacement, so an item may repeat.
        rng: the run's generator. Draw every random number from it (``rng.random``,
            ``rng.choice``), never from ``np.random``'s global one: a run must replay from its seed.

    Returns:
        (B,) int indices in 0 .. N-1 (an item of probability 0 is never drawn).
    """
    raise NotImplementedError("Exercise 6.2: sample_by_priority is not written yet; see its docstring")


def importance_weights(probabilities: np.ndarray, indices: np.ndarray, beta: float) -> np.ndarray:
    """Exercise 6.3: the drawn rows' importance weights, ``w_j = (N P(i_j))^(−β) / mean_k (N P(i_k))^(−β)``.

    A uniform draw has N P(i) = 1 for every item; an item drawn more often than
    that is down-weighted by (N P(i))^(−β). Dividing by the mean of the B drawn
    rows' raw weights (the self-normalised estimate) makes the weights average
    exactly 1 over the batch: the demonstration rows keep the share of the
    critic's loss that their number in the batch gives them, as uniform draws
    would, however skewed P is. (Dividing by the largest weight any item can
    have, as PER does, would shrink every demonstration row below the agent's
    rows, which weigh 1: a smaller share of the loss, not a correction.) With
    β = 1 the weighted mean loss estimates the uniform draw's mean loss.

    Args:
        probabilities: (N,) P(i) of every item (``sampling_probabilities``).
        indices: (B,) int, the items drawn (``sample_by_priority``); repeats allowed.
        beta: β in [0, 1]: 0 no correction (all weights 1), 1 full correction.

    Returns:
        (B,) float weights, one per drawn row, > 0, with mean 1.
    """
    raise NotImplementedError("Exercise 6.3: importance_weights is not written yet; see its docstring")


def updated_priorities(
    priorities: np.ndarray, indices: np.ndarray, td_errors: np.ndarray, eps: float
) -> np.ndarray:
    """Exercise 6.4: the priorities after an update, ``p_i = |δ_i| + ε`` for the items just trained on.

    Args:
        priorities: (N,) the priorities before; left unchanged (return a new array).
        indices: (B,) int, the items of this update's demonstration rows.
        td_errors: (B,) their TD errors δ, row j the error of item ``indices[j]``
            (any sign: the priority is its absolute value).
        eps: ε > 0. Without it an item the critic fits exactly gets priority 0
            and is never drawn again, however wrong it becomes later.

    Returns:
        (N,) float the new priorities: item ``indices[j]`` gets ``|td_errors[j]| + ε``
        (a repeated index keeps its last row's), every other item keeps its own.
    """
    raise NotImplementedError("Exercise 6.4: updated_priorities is not written yet; see its docstring")
