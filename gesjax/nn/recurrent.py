"""A recurrent actor-critic assembled from an observation encoder, a GRU core and two heads.

Parameters: {"encoder": ..., "gru": ..., "actor": [...], "critic": [...]} (each head a list of
dense layers: an optional ReLU hidden layer of `head_hidden` units, then the output). The hidden state is
float32 [B, gru_size]. Before each step the hidden state is zeroed where `reset` is true
(the observation is the first of an episode), both in `apply_step` (rollout) and in
`apply_sequence` (update), so the two see exactly the same recurrence.
"""

from dataclasses import dataclass
from typing import Any, Callable

import jax
import jax.numpy as jnp

from gesjax.nn.layers import dense, dense_init, gru_cell, gru_init, gru_inputs, gru_update

Encoder = Callable[[Any, Any], jax.Array]  # (encoder_params, obs with leading [N]) -> float32[N, F]


@dataclass(frozen=True)
class RecurrentPolicy:
    """A GRU actor-critic; `encode` maps a batch of observations to features.

    init_encoder(key) -> encoder params; feature_dim is encode's output width; head_hidden > 0
    puts a ReLU layer of that width in each of the actor and critic heads. Optionally,
    encode_input(encoder params, name, x [M, ...]) -> float32[M, d] encodes one observation
    entry row by row, and encode then takes obs["encoded"][name] (rows so encoded) in place
    of obs[name]: a learner may so encode an input once for many steps (e.g. an episode's
    gesture).
    """

    init_encoder: Callable[[jax.Array], Any]
    encode: Encoder
    feature_dim: int
    gru_size: int
    num_actions: int
    dtype: Any = jnp.float32
    head_hidden: int = 0
    encode_input: Callable[[Any, str, jax.Array], jax.Array] | None = None

    def init(self, key: jax.Array) -> dict:
        """Fresh parameters: orthogonal init, actor head scaled 0.01, critic head 1.0."""
        k_enc, k_gru, k_actor, k_critic = jax.random.split(key, 4)
        return {
            "encoder": self.init_encoder(k_enc),
            "gru": gru_init(k_gru, self.feature_dim, self.gru_size),
            "actor": self._init_head(k_actor, self.num_actions, 0.01),
            "critic": self._init_head(k_critic, 1, 1.0),
        }

    def _init_head(self, key, out_dim: int, out_scale: float) -> list:
        k_hidden, k_out = jax.random.split(key)
        if self.head_hidden <= 0:
            return [dense_init(k_out, self.gru_size, out_dim, scale=out_scale)]
        return [dense_init(k_hidden, self.gru_size, self.head_hidden),
                dense_init(k_out, self.head_hidden, out_dim, scale=out_scale)]

    def _head(self, layers: list, x: jax.Array) -> jax.Array:
        for layer in layers[:-1]:
            x = jax.nn.relu(dense(layer, x, self.dtype))
        return dense(layers[-1], x, self.dtype)

    def initial_hidden(self, batch: int) -> jax.Array:
        """Zero hidden state float32[batch, gru_size]."""
        return jnp.zeros((batch, self.gru_size), jnp.float32)

    def heads(self, params: dict, h: jax.Array) -> tuple[jax.Array, jax.Array]:
        """(logits [..., A], value [...]) from GRU outputs."""
        logits = self._head(params["actor"], h)
        value = self._head(params["critic"], h)[..., 0]
        return logits, value

    def apply_step(self, params: dict, h: jax.Array, obs: Any, reset: jax.Array):
        """One step for a batch: obs leaves [B, ...], reset bool[B]. Returns (h', logits, value)."""
        features = self.encode(params["encoder"], obs)
        h = jnp.where(reset[:, None], 0.0, h)
        h = gru_cell(params["gru"], h, features, self.dtype)
        logits, value = self.heads(params, h)
        return h, logits, value

    def apply_sequence(self, params: dict, h: jax.Array, obs: Any, resets: jax.Array):
        """A whole rollout: obs leaves [T, B, ...], resets bool[T, B], h the hidden state before
        step 0. The encoder and the GRU's input matmul run once over all T*B observations; the
        scan over T carries only the recurrent half.
        Returns (h after the last step, logits [T, B, A], values [T, B])."""
        t, b = resets.shape
        flat = jax.tree.map(lambda x: x.reshape((t * b,) + x.shape[2:]), obs)
        features = self.encode(params["encoder"], flat)
        gx = gru_inputs(params["gru"], features, self.dtype).reshape(t, b, -1)

        def step(carry, inputs):
            gx_t, reset = inputs
            carry = jnp.where(reset[:, None], 0.0, carry)
            carry = gru_update(params["gru"], carry, gx_t, self.dtype)
            return carry, carry

        h_last, outputs = jax.lax.scan(step, h, (gx, resets))
        logits, values = self.heads(params, outputs)
        return h_last, logits, values
