"""Env docstrings in Gymnasium v5's layout, generated from the robots' and tasks' declarations.

The tables (action modes, observation fields, reward terms, endings) come from the same
constants the env runs on, so the docs cannot drift from the code.
"""

from __future__ import annotations

from terrain_env.robots.observation import ObservationLayout


def _para(text: str) -> str:
    return " ".join(text.split())


def env_docstring(*, summary: str, action_modes: dict[str, tuple[int, str]], action_note: str,
                  observation: ObservationLayout, observation_note: str,
                  terms: dict[str, str], reward_note: str, starting_state: str,
                  episode_end: tuple[str, ...], info: str, arguments: str,
                  versions: str = "v0: first release.") -> str:
    """A Markdown docstring with Gymnasium v5's sections."""
    actions = ["| `action_mode` | shape | meaning |", "| --- | --- | --- |"]
    actions += [f"| `{m}` | ({n},) | {doc} |" for m, (n, doc) in action_modes.items()]
    rewards = ["| term | meaning |", "| --- | --- |"]
    rewards += [f"| `{k}` | {doc} |" for k, doc in terms.items()]
    if any("|" in doc for doc in terms.values()) or any("|" in d for _, d in action_modes.values()):
        raise ValueError("table cells must not contain '|' (it splits the Markdown table)")
    ends = ", ".join(f'`"{e}"`' for e in episode_end)
    return "\n\n".join([
        _para(summary),
        "## Action Space", "\n".join(actions), _para(action_note),
        "## Observation Space", _para(observation_note), observation.markdown(),
        "## Rewards", "\n".join(rewards), _para(reward_note),
        "## Starting State", _para(starting_state),
        "## Episode End",
        _para(f"Terminated when ``info['termination']`` is one of {ends}, or "
              '`"physics_error"` when the simulation blew up (the observation is then zeros and '
              "only the failure term is paid). Truncated after the task's `time_limit_s` "
              "seconds of simulated time, at any `frame_skip`. `step()` before the first "
              "`reset()` raises `gymnasium.error.ResetNeeded`. Stepping on after "
              "`terminated` without a reset is undefined: the env warns once per episode and "
              "keeps simulating (the failure penalty may be paid again). A pickled or "
              "deep-copied env is rebuilt from its constructor arguments (as with Gymnasium's "
              "`EzPickle`) and starts afresh at its next `reset()`."),
        "## Info", _para(info),
        "## Arguments", _para(arguments),
        "## Version History", _para(versions),
    ]) + "\n"
