"""The command line's process set-up: XLA options and the persistent compilation cache.

The cache tests run in subprocesses with ``XDG_CACHE_HOME`` in a temporary directory:
the user's cache directory is never written (``tests/conftest.py`` also sets
``MODWORM_NO_COMPILE_CACHE=1`` for everything else).
"""

from __future__ import annotations

import os
import subprocess
import sys

from modworm._compile_setup import (
    CLI_XLA_OPTIONS,
    NO_COMPILE_CACHE_ENV,
    enable_compile_cache,
    with_cli_xla_flags,
)


def test_cli_xla_flags_are_added_unless_the_user_set_them():
    assert with_cli_xla_flags(None).split() == list(CLI_XLA_OPTIONS)
    mine = "--xla_cpu_use_fusion_emitters=true --xla_dump_to=/tmp/x"
    out = with_cli_xla_flags(mine).split()
    assert out[:2] == mine.split()  # kept, in order
    assert "--xla_cpu_use_fusion_emitters=false" not in out  # the user's value wins
    assert any(o.startswith("--xla_backend_extra_options=") for o in out)
    own = "--xla_backend_extra_options=xla_cpu_small_while_loop_byte_threshold=0"
    assert with_cli_xla_flags(own).split().count(own) == 1
    assert len([o for o in with_cli_xla_flags(own).split() if "extra_options" in o]) == 1


def test_cache_stays_off_with_the_environment_variable(monkeypatch):
    monkeypatch.setenv(NO_COMPILE_CACHE_ENV, "1")
    assert enable_compile_cache() is None


def _run(code: str, tmp_path, **env_changes) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env.pop(NO_COMPILE_CACHE_ENV, None)
    env.pop("JAX_COMPILATION_CACHE_DIR", None)
    env["XDG_CACHE_HOME"] = str(tmp_path / "xdg")
    env.update(env_changes)
    return subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )


_CLI_THEN_COMPILE = """
import sys
from modworm.cli import main
main(sys.argv[1:] or ["neurons", "--group", "motor"])
import jax, jax.numpy as jnp
print("CACHE", jax.config.jax_compilation_cache_dir)
jax.jit(lambda x: jnp.sin(x) * 3.0)(1.0).block_until_ready()
"""


def test_cli_caches_compiled_programs_in_the_user_cache_dir(tmp_path):
    r = _run(_CLI_THEN_COMPILE, tmp_path)
    assert r.returncode == 0, r.stderr
    where = tmp_path / "xdg" / "modworm" / "jax"
    assert f"CACHE {where}" in r.stdout
    assert any(where.iterdir()), "a compiled program should have been written"


def test_no_compile_cache_flag_and_variable_turn_it_off(tmp_path):
    code = _CLI_THEN_COMPILE.replace('["neurons"', '["--no-compile-cache", "neurons"')
    r = _run(code, tmp_path)
    assert r.returncode == 0, r.stderr
    assert "CACHE None" in r.stdout
    r = _run(_CLI_THEN_COMPILE, tmp_path, **{NO_COMPILE_CACHE_ENV: "1"})
    assert r.returncode == 0, r.stderr
    assert "CACHE None" in r.stdout
    assert not (tmp_path / "xdg" / "modworm" / "jax").exists()



def test_a_cache_folder_given_to_jax_caches_small_programs_too(tmp_path):
    """With ``JAX_COMPILATION_CACHE_DIR`` set, the command line keeps that folder and
    still caches every program (JAX's own threshold skips those compiled in under 1 s:
    a run's ~25 small programs, 1.4 s of a repeated 1 s run). Both set-ups: JAX not yet
    imported (deferred to environment variables) and already imported."""
    for case, code in (("deferred", _CLI_THEN_COMPILE),
                       ("imported", "import jax\n" + _CLI_THEN_COMPILE)):  # fmt: skip
        own = tmp_path / f"own-cache-{case}"
        r = _run(code, tmp_path, JAX_COMPILATION_CACHE_DIR=str(own))
        assert r.returncode == 0, r.stderr
        assert f"CACHE {own}" in r.stdout, case
        assert own.is_dir() and any(own.iterdir()), f"{case}: the small program was not cached"
