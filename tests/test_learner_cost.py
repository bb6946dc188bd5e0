"""benchmarks/learner_cost.py's footing, without compiling the learner: XLA's cost analysis
counts a loop's body once whatever its trip count (why the script measures one-step programs
and scales them itself), a matmul as 2 x m x n x k FLOPs, and what a rate makes of a cost
against the H100's peaks."""

import sys

import jax
import jax.numpy as jnp
import pytest

from gesjax import REPO_ROOT

sys.path.insert(0, str(REPO_ROOT / "benchmarks"))
import learner_cost  # noqa: E402


def scanned_matmuls(n: int):
    def f(x):
        return jax.lax.scan(lambda c, _: (jnp.tanh(c @ c), None), x, None, length=n)[0]
    return f


def test_a_loop_body_counts_once_whatever_its_trip_count():
    x = jax.ShapeDtypeStruct((32, 32), jnp.float32)
    once, many = (learner_cost.analysed(scanned_matmuls(n), x)["flops"] for n in (1, 50))
    assert many == pytest.approx(once, abs=8)   # the loop counter aside
    assert once == pytest.approx(2 * 32 ** 3, rel=0.01)   # the matmul; tanh is a transcendental


def test_rates_against_the_h100_peaks():
    total = {"flops": 400e6, "bytes": 10e6, "transcendentals": 0.0}
    q = learner_cost.against_peaks(total, 120_000, "float32")
    assert q["tflop_s"] == pytest.approx(48.0)
    assert q["fraction_of_peak"]["tf32"] == pytest.approx(48e12 / 494.7e12)
    assert q["tb_s"] == pytest.approx(1.2) and q["fraction_of_hbm"] == pytest.approx(1.2 / 3.35)
    assert q["intensity"] == pytest.approx(40.0) and q["below_ridge"]   # TF32's ridge: 148 FLOP/byte
    assert q["sps_at_roofline"] == pytest.approx(3.35e12 / 10e6)        # bandwidth-bound
    assert learner_cost.against_peaks(total, 1, "bfloat16")["matmul_peak"] == "bf16"
