"""auvnav.cosim.hardexit: the one os._exit ending, flushed, with no atexit handler run."""

import subprocess
import sys

from auvnav.cosim.hardexit import script_tail

BODY = ("import atexit, sys\natexit.register(lambda: print('atexit ran'))\n"
        "sys.stdout.write('out, unflushed'); sys.stderr.write('err, unflushed')\ncode = 5\n")


def _run(script):
    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)


def test_hard_exit_flushes_both_streams_and_skips_atexit():
    proc = _run(BODY + "from auvnav.cosim.hardexit import hard_exit\nhard_exit(code)\n")
    assert (proc.returncode, proc.stdout, proc.stderr) == (5, "out, unflushed", "err, unflushed")


def test_script_tail_is_the_same_ending_without_auvnav():
    proc = _run(BODY + script_tail("code") + "print('not reached')\n")
    assert (proc.returncode, proc.stdout, proc.stderr) == (5, "out, unflushed", "err, unflushed")
    proc = _run("import sys\n" + script_tail() + "\nprint('not reached')\n")
    assert (proc.returncode, proc.stdout) == (0, "")
    assert "auvnav" not in script_tail()
