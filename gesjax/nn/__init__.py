"""Pure-JAX neural-network layers and policies (plain dict parameters, no flax).

Layers (`layers`): dense, conv2d (NHWC; strided ones also as space-to-depth), conv1d,
embedding, layer norm, GRU cell, adaptive average pooling; orthogonal init via QR (`init`);
bfloat16 compute with float32 parameters and accumulation (`precision`). Policies: `RecurrentPolicy` (encoder + GRU +
actor/critic, sequence apply with resets) and the Ges-THOR policy (`PolicyConfig`, `make_policy`, `init_policy`, `initial_hidden`,
`apply_sequence`, `apply_step`).
"""

from gesjax.nn.init import orthogonal, zeros
from gesjax.nn.layers import (adaptive_avg_pool2d, conv1d, conv1d_init, conv2d, conv2d_init,
                              conv2d_space_to_depth, dense, dense_init, embed, embedding_init,
                              gru_cell, gru_init, gru_inputs, gru_update, layer_norm,
                              layer_norm_init, space_to_depth)
from gesjax.nn.policy import (OBS_KEYS, PolicyConfig, apply_sequence, apply_step, init_policy,
                              initial_hidden, make_policy)
from gesjax.nn.precision import compute_dtype
from gesjax.nn.recurrent import RecurrentPolicy
