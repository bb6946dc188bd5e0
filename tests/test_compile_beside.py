"""runs.training.compile_beside: the validation evaluator compiles on its own thread while the
caller goes on (training need not wait for both compiles), and the first wait returns its
seconds and prints them once."""

import threading

from gesjax.runs.training import compile_beside


class SlowEvaluator:
    """An evaluator whose compile blocks until released, recording what it was given."""

    def __init__(self):
        self.release, self.started, self.given = threading.Event(), threading.Event(), None

    def compile(self, params) -> float:
        self.given = params
        self.started.set()
        assert self.release.wait(timeout=30)
        return 12.5


def test_the_evaluator_compiles_beside_the_caller_and_reports_once(capsys):
    evaluator = SlowEvaluator()
    wait = compile_beside(evaluator, {"w": 1})
    assert evaluator.started.wait(timeout=30)      # compiling on its thread ...
    assert "validation" not in capsys.readouterr().out   # ... while the caller goes on
    evaluator.release.set()
    assert wait() == 12.5 and wait() == 12.5 and evaluator.given == {"w": 1}
    out = capsys.readouterr().out
    assert out.count("compile time of the validation evaluation: 12.5 s") == 1
