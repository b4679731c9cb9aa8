"""SB3 checkpoints written atomically, so a killed run never leaves a truncated checkpoint."""

from __future__ import annotations

from stable_baselines3.common.callbacks import CheckpointCallback

from terrain_env.utils.files import atomic_path


class AtomicCheckpointCallback(CheckpointCallback):
    """SB3's ``CheckpointCallback`` (same names and schedule) for the model and its
    ``VecNormalize``, each saved to a temporary name then renamed; replay buffers are not
    saved (``save_replay_buffer=True`` is refused)."""

    def __init__(self, *args, save_replay_buffer: bool = False, **kwargs) -> None:
        if save_replay_buffer:
            raise ValueError("AtomicCheckpointCallback does not save replay buffers "
                             "(save_replay_buffer=True); use SB3's CheckpointCallback")
        super().__init__(*args, **kwargs)

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq:
            return True
        with atomic_path(self._checkpoint_path(extension="zip")) as tmp:
            self.model.save(tmp)
        venv = self.model.get_vec_normalize_env()
        if self.save_vecnormalize and venv is not None:
            with atomic_path(self._checkpoint_path("vecnormalize_", extension="pkl")) as tmp:
                venv.save(tmp)
        return True
