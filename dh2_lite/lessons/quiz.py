"""Self-check quizzes: a few questions at the end of each lesson, checked at once.

Each lesson ends with "Check yourself": its questions in a text cell, then a code cell
where you fill in ``answers = {1: None, 2: None, ...}`` (a letter for a multiple choice,
a number for a numeric question) and run ``check("NN", answers)``. Every answer is
reported right or wrong with one line that says why and where to reread it (the lesson's
section, or the paper's); an answer left at ``None`` is "not answered yet".

The questions live here, one tuple per lesson in ``QUIZZES``, so the answers are not in
sight while you think; the lesson's text cell shows the same words (``markdown(lesson)``
writes them, and ``tests/test_quiz.py`` checks the two agree).
"""

from __future__ import annotations

import math
import string
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

RIGHT, WRONG, UNANSWERED = "right", "wrong", "not answered yet"
"""The three verdicts ``mark`` gives."""


@dataclass(frozen=True)
class Question:
    """One question: multiple choice when ``choices`` is given, numeric otherwise."""

    text: str
    """The question, as the lesson's text cell shows it."""
    answer: str | float
    """The right choice's letter (``"a"``, ``"b"``...) or, for a numeric question, the number."""
    explanation: str
    """One line: why that is the answer, and where it is taught (a lesson section or the paper)."""
    choices: tuple[str, ...] = ()
    """The options, lettered a, b, c... in this order; empty for a numeric question."""
    tolerance: float = 0.0
    """Numeric questions: how far (absolute) an answer may be from ``answer`` and still be right."""

    @property
    def letters(self) -> str:
        """``"abc"`` for three choices; ``""`` for a numeric question."""
        return string.ascii_lowercase[: len(self.choices)]


def mark(question: Question, given: object) -> str:
    """``RIGHT``, ``WRONG`` or ``UNANSWERED`` (``given`` is None) for one answer.

    A multiple choice takes a letter, in either case and with spaces around it; a numeric
    question takes an int, a float or a string that reads as one, right within ``tolerance``.
    """
    if given is None:
        return UNANSWERED
    if question.choices:
        return RIGHT if str(given).strip().lower() == question.answer else WRONG
    if isinstance(given, bool):  # True is an int in Python, never a numeric answer
        return WRONG
    try:
        value = float(given)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return WRONG
    return (
        RIGHT if math.isfinite(value) and abs(value - float(question.answer)) <= question.tolerance else WRONG
    )


def check(lesson: str, answers: Mapping[int, object]) -> list[str]:
    """Print a verdict and its explanation for each of lesson ``lesson``'s questions; return the verdicts.

    ``answers`` maps the question number (1, 2, ...) to your answer; a missing number counts
    as not answered yet.
    """
    questions = QUIZZES[lesson]
    verdicts = []
    for number, question in enumerate(questions, start=1):
        given = answers.get(number)
        verdict = mark(question, given)
        verdicts.append(verdict)
        if verdict == UNANSWERED:
            expected = (
                f"a letter ({question.letters[0]} to {question.letters[-1]})"
                if question.choices
                else "a number"
            )
            print(f"{number} · not answered yet: put {expected} in answers[{number}]")
        else:
            said = "" if verdict == RIGHT else f" (you answered {given!r})"
            print(f"{number} · {verdict}{said}. {question.explanation}")
    right, open_ = verdicts.count(RIGHT), verdicts.count(UNANSWERED)
    print(f"{right} of {len(questions)} right" + (f", {open_} not answered yet" if open_ else ""))
    return verdicts


def markdown(lesson: str, width: int = 100) -> str:
    """The questions of ``lesson`` as the lesson's text cell shows them (lines of at most ``width``)."""
    return "\n\n".join(_question_markdown(number, q, width) for number, q in enumerate(QUIZZES[lesson], 1))


def _question_markdown(number: int, question: Question, width: int) -> str:
    kind = "" if question.choices else " *(a number)*"
    lines = textwrap.wrap(f"**{number}.** {question.text}{kind}", width)
    for letter, choice in zip(question.letters, question.choices):
        lines += textwrap.wrap(f"- ({letter}) {choice}", width, subsequent_indent="  ")
    return "\n".join(lines)


def _q(text: str, answer: str | float, explanation: str, *choices: str, tolerance: float = 0.0) -> Question:
    return Question(text, answer, explanation, tuple(choices), tolerance)


QUIZZES: dict[str, Sequence[Question]] = {
    "00": (
        _q(
            "Which command runs this notebook's checks of the machine from a terminal?",
            "b",
            "The lesson's opening: `python -m dh2_lite doctor` runs the same checks; `grade` scores "
            'your exercises ("Your exercises").',
            "`python -m dh2_lite grade`",
            "`python -m dh2_lite doctor`",
            "`jupyter lab notebooks/`",
        ),
        _q(
            "Until you have written an exercise function, what does a lesson run in its place?",
            "c",
            '"How the course works": the notebook uses the reference solution and prints a `NOTE:` '
            "saying so, so every lesson runs top to bottom from day one.",
            "nothing: the cell stops with `NotImplementedError`",
            "a random function of the same signature",
            "the reference solution, with a `NOTE:` saying so",
        ),
        _q(
            "Which environment variable makes every lesson run with tiny budgets, in seconds?",
            "a",
            "The parameters cell: `SMOKE` is read from `DH2_SMOKE=1`; `DH2_IMPL` picks whose exercise "
            "code runs, `MUJOCO_GL` the OpenGL backend.",
            "`DH2_SMOKE=1`",
            "`DH2_IMPL=solutions`",
            "`MUJOCO_GL=egl`",
        ),
        _q(
            "How many Fetch tasks does the course train on, as the DH² paper does?",
            4,
            '"A frame of each task": Reach, Push, PickAndPlace and Slide, the four of the paper\'s §5.1.',
        ),
    ),
    "01": (
        _q(
            "Value iteration on the maze starts from V = 0, with reward −1 per step and γ = 1. "
            "What is V(start) after one sweep?",
            -1,
            '"Exercise 1.1–1.2": one sweep makes every non-goal state worth −1, since information '
            "travels one step per sweep.",
        ),
        _q(
            "With γ = 1, what is V*(start), once value iteration has converged?",
            -15,
            "With γ = 1 the values are exactly minus the steps to the goal, and the shortest path "
            "from S to G is 15 steps.",
        ),
        _q(
            "Which Bellman equation does DDPG's critic solve?",
            "b",
            "The lesson's opening: the critic solves the expectation equation of one deterministic "
            "policy μ, with μ(s′) in place of the max (Lillicrap et al. 2015).",
            "the optimality equation, with max over a′ of Q(s′, a′)",
            "the expectation equation of the policy μ, with Q(s′, μ(s′))",
            "neither: it regresses the Monte-Carlo return of each episode",
        ),
        _q(
            "A Fetch action has 4 dimensions. With 11 levels per dimension, how many discrete actions "
            "would a table need?",
            14641,
            '"Why we cannot stop here": 11⁴ = 14,641 columns, and every max becomes a search.',
        ),
    ),
    "02": (
        _q(
            "A transition whose s′ is terminal (done = 1) has r = −1, Q′(s′, μ′(s′)) = −20 and "
            "γ = 0.98. What is its TD target y?",
            -1,
            '"`terminated` against `truncated`": no reward follows a terminal state, so '
            "y = r + γ (1 − done) Q′ = r.",
            tolerance=1e-6,
        ),
        _q(
            "A Fetch episode stops at its 50-step time limit. Which flag is that, and what does the TD "
            "target do at its last step?",
            "c",
            '"`terminated` against `truncated`": a time limit is `truncated`; s′ still has a future, '
            "so only `terminated` may set done.",
            "`terminated`: done = 1 and y = r",
            "`truncated`: done = 1 and y = r",
            "`truncated`: done stays 0 and y = r + γ Q′(s′, μ′(s′))",
        ),
        _q(
            "Why is the critic frozen during the actor step?",
            "a",
            '"Why the critic is frozen during the actor step": otherwise the critic flatters the '
            "actor instead of predicting returns, and every TD target inflates.",
            "the actor's loss flows through the critic, and a step on the critic's weights would "
            "lower it by raising Q everywhere",
            "to save the time of one backward pass",
            "the critic's loss has no gradient during the actor step",
        ),
        _q(
            "What does the deterministic policy gradient gain over the stochastic one, as Silver et "
            "al. (2014) put it?",
            "b",
            '"The deterministic policy gradient": a stochastic policy handles continuous actions too, '
            "by sampling; the deterministic gradient integrates over states only, so it may need "
            "fewer samples.",
            "it is the only policy gradient that works for continuous actions",
            "it integrates over states only, not over states and actions: less variance",
            "it needs no critic",
        ),
        _q(
            "With rewards in {−1, 0} and γ = 0.98, what is the lowest discounted return, where the "
            "agent clips its TD targets?",
            -50,
            '"Two guards the agent adds": no discounted return lies below −1/(1 − γ) = −50.',
            tolerance=1e-6,
        ),
    ),
    "03": (
        _q(
            "With k = 4, what share of a minibatch does HER relabel?",
            0.8,
            "The lesson's opening and the batch slider: a share k/(k + 1) = 4/5 gets a goal achieved "
            "later in its episode.",
            tolerance=0.005,
        ),
        _q(
            "Transition t gets a new goal g′. Which achieved goal does its recomputed reward judge?",
            "b",
            "The lesson's opening (`dh2_lite/rl/her.py`): the reward of transition t is "
            "`compute_reward(achieved_goal[t + 1], g′)`, the goal its action achieved.",
            "`achieved_goal[t]`",
            "`achieved_goal[t + 1]`",
            "the episode's last achieved goal, always",
        ),
        _q(
            "Which facts make relabelling a stored transition allowed?",
            "a",
            '"Why HER is allowed": each of the three is needed (Andrychowicz et al. 2017, §3.3); '
            "episodes must *not* end on success.",
            "the dynamics do not depend on the goal, the reward depends only on the achieved goal and "
            "the goal, and the learner is off-policy",
            "episodes end as soon as the goal is reached, and the policy is stochastic",
            "the learner is on-policy, and the old reward is kept",
        ),
        _q(
            "Which goal strategy does the DH² paper's §3.3 describe?",
            "b",
            "The lesson's opening: §3.3 stores the episode again as if its final state S′ had been "
            "the goal (final); the course uses future, from the HER paper.",
            "future",
            "final",
            "episode",
            "random",
        ),
    ),
    "04": (
        _q(
            "A minibatch holds B = 512 agent transitions and N = 128 demonstration transitions (the "
            "`fast` preset). What share of its rows are demonstrations?",
            0.2,
            '"Exercise 4.1": the demo share is N/(B + N) = 128/640.',
            tolerance=0.005,
        ),
        _q(
            "On a demonstration row, when does the Q-filter keep the cloning term?",
            "a",
            "The lesson's loss (Nair et al. 2018): m_i = [Q(s_i, a_i) > Q(s_i, μ(s_i))], clone only "
            "where the critic rates the demonstrator's action above the actor's.",
            "when Q(s, a_demo) > Q(s, μ(s))",
            "when Q(s, μ(s)) > Q(s, a_demo)",
            "when the demonstration episode succeeded",
        ),
        _q(
            "Which of these is in the DH² paper itself?",
            "c",
            "The lesson's opening: the paper samples demonstrations into every minibatch (§4.1) and "
            "stops there; the BC loss and the Q-filter are Nair et al. (2018)'s (`dh2_bc`).",
            "the behaviour-cloning loss",
            "the Q-filter",
            "a demonstration buffer sampled into every minibatch",
        ),
        _q(
            "Why does behaviour cloning alone stall?",
            "b",
            '"Behaviour cloning alone, against DH²": distribution shift (Ross, Gordon and Bagnell '
            "2011); it has no reward to tell it which of its own mistakes matter.",
            "its critic overestimates the demonstrations",
            "it learns only the states the demonstrator visited, and its own errors take it where no "
            "demonstration went",
            "its exploration noise is too small",
        ),
    ),
    "05": (
        _q(
            "With `TRAIN = False` (class mode, full mode), what does the lesson train?",
            "a",
            "The lesson's opening: class mode reads the course's Table 1 (`results/table1.json`) and "
            "plays the policies shipped in `pretrained/`.",
            "nothing",
            "DH² and DDPG + HER on `ENV_ID`",
            "all four tasks, one seed each",
        ),
        _q(
            'How does `preset("paper")` read §5.4\'s "a 4 layer network with 512 hidden units per layer"?',
            "b",
            '"Settings": four hidden layers of 512; the words could also mean four layers in all.',
            "four layers in all, 512 units wide",
            "four hidden layers of 512 units",
            "the library's three hidden layers of 128",
        ),
        _q(
            "What test protocol does the DH² paper state for its success rates?",
            "c",
            "The lesson's opening: the paper reports success rates but states no test protocol "
            "(lesson 06 says more).",
            "100 fresh test episodes per seed",
            "10 test episodes at the end of every epoch",
            "none",
        ),
        _q(
            "In the `fast` loop (4 episodes of 50 steps a cycle, 10 cycles an epoch), how many "
            "environment steps lie between two tests?",
            2000,
            '"Settings", the loop\'s table: 10 cycles × 4 episodes × 50 steps = 2,000 steps.',
        ),
    ),
    "06": (
        _q(
            "The paper's eq. 2 prints the critic loss as 1/N Σ (y_i − Q(s_i, a_i)²). What goes wrong?",
            "a",
            '"Read the paper critically", 1: with the square inside, the gradient in Q is −2Q '
            "whatever y is; DDPG's loss is (y_i − Q(s_i, a_i))².",
            "the target y drops out of the gradient, which pushes Q away from 0 without bound",
            "nothing: it is DDPG's mean squared error",
            "it averages over N where it should sum",
        ),
        _q(
            "§3.2.2 prints the soft update as θ ← τθ + (1 − τ)θ. As printed, what does it do?",
            "c",
            '"Read the paper critically", 2: it says θ ← θ; the target weights θ′ belong on the '
            "left and in the second term (Lillicrap et al. 2015, §3).",
            "copies the online network into the target",
            "moves the target network slowly towards the online one",
            "nothing: it changes no weight",
        ),
        _q(
            "What is wrong with §3.3's relabelled trajectory {(S_0, S′, a_0, r_0, S_1), ...}?",
            "b",
            '"Read the paper critically", 3: HER recomputes each reward for the new goal '
            "(Andrychowicz et al. 2017, Algorithm 1); with the old ones a failed episode stays all −1.",
            "it takes the final state S′ as the new goal",
            "it keeps the old goal's rewards r_t instead of recomputing them for S′",
            "it stores the episode a second time",
        ),
        _q(
            'Who proposed DDPG, "Continuous control with deep reinforcement learning"?',
            "b",
            '"Read the paper critically", 4: Lillicrap et al. (2015); Silver et al. (2014) gave the '
            "deterministic policy gradient, though the paper's §1 credits them with DDPG.",
            "Silver et al. (2014)",
            "Lillicrap et al. (2015)",
            "Andrychowicz et al. (2017)",
        ),
        _q(
            "On how many fresh episodes does the course's Table 1 test each run's last policy?",
            100,
            "The lesson's opening: each run's last policy (not its best test) is tested on 100 fresh "
            "episodes, other than the ten of its training curve.",
        ),
    ),
    "07": (
        _q(
            "Rewards are −1 or 0 and an episode is cut off at its time limit. Where the critic's "
            "Q(s_t, μ(s_t)) lies above the return G_t the episode collected from s_t, the critic...",
            "a",
            '"A run, one epoch at a time": what G_t leaves out is ≤ 0, so G_t is at least the true '
            "value; only a Q below G_t can be the cut-off future.",
            "overestimates, for sure",
            "may be right: the cut-off future explains the gap",
            "underestimates",
        ),
        _q(
            "Which three changes does TD3 (Fujimoto et al. 2018) make to DDPG against overestimation?",
            "b",
            '"The answer to overestimation: TD3": the smaller of two critics\' values in the target, '
            "clipped noise on the target action, and the actor updated once every d critic updates.",
            "return clipping, the action penalty and input normalisers",
            "clipped double Q-learning, target policy smoothing and delayed policy updates",
            "HER, a demonstration buffer and the Q-filter",
        ),
        _q(
            "A normaliser's standard deviation sits at its floor, eps = 0.01. By how much does the "
            "network's input change when that dimension moves by 0.001 (a millimetre)?",
            0.1,
            '"The normalisers": the change is divided by the std, 0.001 / 0.01 = 0.1.',
            tolerance=1e-6,
        ),
        _q(
            "After a run first tests 0.9 on 20 episodes, its next twenty 20-episode tests average 0.9, "
            "and the lowest of them reads 0.75. What does that lowest test show?",
            "c",
            '"Is a dip real?": a test of 20 episodes at p = 0.9 has a standard deviation of 0.067, and '
            "the lowest of twenty such tests is 0.75 or less 59 % of the time with no change at all; "
            "compare the tests' spread with that noise (spread_over_test_noise) before calling it a fall.",
            "the policy collapsed for a while",
            "the critic overestimates",
            "nothing by itself: an unchanging policy at 0.9 draws a test that low more often than not",
        ),
    ),
}
"""Every lesson's questions, keyed by the lesson's number (``"00"`` ... ``"07"``)."""
