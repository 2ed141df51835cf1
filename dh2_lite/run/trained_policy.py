"""Loading a trained agent, for evaluation, videos and notebooks.

From a run's ``checkpoint.pt``, or from a policy shipped in ``pretrained/`` (its ``.json`` or
``.safetensors``, see ``dh2_lite.run.pretrained``).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from dh2_lite.errors import UserError, first_line
from dh2_lite.rl.agent import DDPGAgent
from dh2_lite.rl.config import algorithm_of
from dh2_lite.run.checkpoint import check_run_description, load_checkpoint

if TYPE_CHECKING:
    import gymnasium


def load_agent(path: str | Path, device: str = "cpu") -> tuple[DDPGAgent, dict]:
    """(agent, metadata) from ``checkpoint.pt`` or a shipped policy; metadata has env_id, algo, config.

    The agent plays and is not trained further (``learns=False``): to go on training a run, resume
    it (``TrainRequest(resume=True)``), which also restores its replay buffer and optimizers.
    """
    from dh2_lite.run.pretrained import is_policy_file, load_policy

    if is_policy_file(path):
        return load_policy(path, device)
    state, metadata = load_checkpoint(Path(path))  # its tensors are finite
    # The task, the sizes and the settings, before anything is built: a 79 kB file naming
    # BitFlipping-400000000, or widths of 10**7, is refused in one line.
    dimensions, config = check_run_description(
        metadata["env_id"], metadata["dimensions"], metadata["config"], Path(path)
    )
    try:
        agent = DDPGAgent(dimensions, config.algorithm, device, learns=False)  # to play: no optimizers
        agent.load_state_dict(state)
        metadata["algo"] = algorithm_of(metadata["algo"], metadata["config"])  # older names, today's
    except (KeyError, RuntimeError, TypeError, ValueError, AttributeError) as error:
        raise UserError(
            f"{path} does not match this version of dh2_lite ({type(error).__name__}: "
            f"{first_line(error)}); retrain it"
        ) from None
    return agent, metadata


def check_fits(metadata: dict, env: gymnasium.Env, path: str | Path) -> None:
    """Raise ``UserError`` unless the checkpoint's recorded sizes are those of ``env`` (its task)."""
    from dh2_lite.tasks.envs import env_dimensions

    if metadata["dimensions"] != vars(env_dimensions(env)):
        raise UserError(
            f"{path} records sizes {metadata['dimensions']}, but {metadata['env_id']} has "
            f"{vars(env_dimensions(env))}; the file was edited or is damaged: retrain it"
        )
