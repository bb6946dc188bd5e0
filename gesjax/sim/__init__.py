"""The batched Ges-THOR environment on MuJoCo MJX (docs/interfaces.md, "sim").

```python
from gesjax.sim import EnvConfig, GesThorEnv
env = GesThorEnv(EnvConfig(room_type="kitchen", split="train", method="referencing"))
obs, state = env.reset(key)                       # one env; jax.vmap or env.batch_reset
obs, state, reward, terminated, truncated, info = env.step(key, state, action)
gesture = env.gesture(obs["gesture_spec"])        # float32[100, 95]
```

Images come from the env's ``renderer`` (``sim.renderer.make_renderer`` of the config, or one
passed as ``GesThorEnv(cfg, renderer=...)``); methods and gesture kinds from the registry of
``sim.methods`` (``register_kind``, ``register_method``; ``PAPER_METHODS`` are the paper's).
"""

from gesjax.sim.config import EnvConfig
from gesjax.sim.env import EnvState, GesThorEnv
from gesjax.sim.episodes import Episode
from gesjax.sim.methods import METHODS, PAPER_METHODS, GestureKind, Method, register_kind, register_method
from gesjax.sim.physics import ACTION_NAMES, MOVE_AHEAD, NUM_ACTIONS, ROTATE_LEFT, ROTATE_RIGHT, STOP

__all__ = ["EnvConfig", "GesThorEnv", "EnvState", "Episode", "METHODS", "PAPER_METHODS",
           "GestureKind", "Method", "register_kind", "register_method", "ACTION_NAMES",
           "NUM_ACTIONS", "MOVE_AHEAD", "ROTATE_LEFT", "ROTATE_RIGHT", "STOP"]
