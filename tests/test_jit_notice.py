"""The first-run compile notice (vfix._jit): said on a real compilation, silent when cached."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
from numba import njit

from vfix._jit import CompileNotice, compile_notice

SRC = Path(__file__).resolve().parents[1] / "src"


def _fresh_kernel():  # type: ignore[no-untyped-def]
    """A newly defined numba function: its first call compiles (no cache)."""

    @njit(cache=False)
    def tiny(x):  # type: ignore[no-untyped-def]
        return 2.0 * x + 1.0

    return tiny


def test_notice_on_a_cold_compile_and_silent_once_compiled():
    tiny = _fresh_kernel()
    buf = io.StringIO()
    with compile_notice(stream=buf, interval=0.0) as notice:
        assert tiny(1.5) == 4.0
    text = buf.getvalue()
    assert "compiling control kernels, once, ~" in text
    assert text.splitlines()[-1].startswith("vfix: compiled ")
    assert notice is not None and notice.count >= 1
    assert any(n.endswith("tiny") for n in notice.names)

    buf2 = io.StringIO()
    with compile_notice(stream=buf2) as again:
        assert tiny(2.5) == 6.0  # the compiled signature is reused: no compile event
    assert buf2.getvalue() == ""
    assert again is not None and again.count == 0


def test_progress_is_rate_limited_and_counts_every_signature():
    tiny = _fresh_kernel()
    buf = io.StringIO()
    with compile_notice(stream=buf, interval=1e9) as notice:
        tiny(1.0)  # float64
        tiny(np.int64(1))  # int64: a second signature
        tiny(np.float32(1.0))  # float32: a third
    lines = buf.getvalue().splitlines()
    # the announcement and the summary only: progress lines wait for the (huge) interval
    assert len(lines) == 2, lines
    assert notice is not None and notice.count >= 3
    assert f"compiled {notice.count} functions in" in lines[-1]


def test_disabled_notice_installs_nothing():
    tiny = _fresh_kernel()
    with compile_notice(enabled=False) as notice:
        tiny(1.0)
    assert notice is None


def test_listener_writes_nothing_without_events():
    buf = io.StringIO()
    CompileNotice(stream=buf).close()
    assert buf.getvalue() == ""


def test_disk_cache_hit_is_silent(tmp_path):
    """A cache=True kernel in a fresh process: the notice on the first run, none on the second
    (the kernel loads from the numba cache, here a temporary NUMBA_CACHE_DIR)."""
    mod = tmp_path / "jit_probe_mod.py"
    mod.write_text(
        textwrap.dedent(
            """
            from numba import njit

            @njit(cache=True)
            def probe(x):
                return x * x + 3.0
            """
        )
    )
    script = textwrap.dedent(
        """
        import sys
        from vfix._jit import compile_notice
        sys.path.insert(0, sys.argv[1])
        import jit_probe_mod
        with compile_notice(interval=0.0):
            assert jit_probe_mod.probe(2.0) == 7.0
        """
    )
    env = dict(os.environ)
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "cache")
    env["PYTHONPATH"] = str(SRC) + os.pathsep + env.get("PYTHONPATH", "")

    def run() -> str:
        res = subprocess.run(
            [sys.executable, "-c", script, str(tmp_path)],
            env=env,
            capture_output=True,
            text=True,
            check=True,
        )
        return res.stderr

    first = run()
    assert "compiling control kernels, once" in first
    assert "compiled 1 function in" in first
    second = run()
    assert "compiling" not in second and "compiled" not in second


def test_warmup_runs_every_law_family_without_outputs(monkeypatch, tmp_path, capsys):
    """`vfix warmup` runs the default scenarios (one per law family) without figures, into a
    temporary directory that is gone afterwards, and leaves the current directory alone."""
    import vfix.cli.run as run_mod
    from vfix.cli.main import WARMUP_SCENARIOS, main
    from vfix.scenarios import builtin_scenario_names

    calls = []

    def fake_run(name, out, **kw):  # type: ignore[no-untyped-def]
        calls.append((name, Path(out), kw))
        Path(out).mkdir(parents=True)
        return {"status": "ok"}

    monkeypatch.setattr(run_mod, "run_scenario", fake_run)
    monkeypatch.chdir(tmp_path)
    assert main(["warmup"]) == 0
    assert [c[0] for c in calls] == list(WARMUP_SCENARIOS)
    assert set(WARMUP_SCENARIOS) <= set(builtin_scenario_names())
    assert all(c[2].get("figures") is False for c in calls)
    assert all(not c[1].exists() for c in calls)  # the temporary directory was removed
    assert list(tmp_path.iterdir()) == []
    err = capsys.readouterr().err
    assert f"[{len(WARMUP_SCENARIOS)}/{len(WARMUP_SCENARIOS)}]" in err
    assert "kernels cached" in err


def test_warmup_of_an_unknown_scenario_is_refused(tmp_path, monkeypatch, capsys):
    from vfix.cli.main import main

    monkeypatch.chdir(tmp_path)
    assert main(["warmup", "no-such-scenario"]) == 2
    assert "no-such-scenario" in capsys.readouterr().err


def test_the_notice_announces_the_seconds_measured_for_the_command(monkeypatch):
    """A cold first run records its compile seconds under its command; the next first run of
    that command (after a source change dropped the cache) announces them as its "~N s"."""
    from vfix import _cache

    recorded: dict[str, float] = {}
    monkeypatch.setattr(_cache, "cache_is_cold", lambda root=None: True)
    monkeypatch.setattr(_cache, "compile_seconds", lambda key, root=None: recorded.get(key))
    monkeypatch.setattr(
        _cache, "record_compile_seconds", lambda key, s, root=None: recorded.__setitem__(key, s)
    )
    buf = io.StringIO()
    with compile_notice(stream=buf, key="run probe") as notice:
        _fresh_kernel()(1.0)
    assert "~90 s" in buf.getvalue()  # nothing measured yet: the default
    assert notice is not None and recorded == {"run probe": notice.seconds}
    recorded["run probe"] = 42.4
    buf = io.StringIO()
    with compile_notice(stream=buf, key="run probe"):
        _fresh_kernel()(1.0)
    assert "compiling control kernels, once, ~42 s" in buf.getvalue()


def test_an_interrupted_first_run_records_no_seconds(monkeypatch):
    from vfix import _cache

    recorded: dict[str, float] = {}
    monkeypatch.setattr(_cache, "cache_is_cold", lambda root=None: True)
    monkeypatch.setattr(
        _cache, "record_compile_seconds", lambda key, s, root=None: recorded.__setitem__(key, s)
    )
    try:
        with compile_notice(stream=io.StringIO(), key="run probe"):
            _fresh_kernel()(1.0)
            raise KeyboardInterrupt
    except KeyboardInterrupt:
        pass
    assert recorded == {}
