"""Messages between a process and its fork (mbsim.channel): arrays come back bit for bit,
whatever their size against the pipe's and their memory order, after later messages have
reused the receiving buffer; a closed end is told apart from a quiet one."""

import os

import numpy as np
import pytest

from mbsim import channel


def _echo(child: channel.Link):
    """The forked side: send back each array with its sum and a Fortran-ordered product."""
    child.keep()
    while True:
        message = child.get(timeout=10.0)
        if message is None or message[0] == "stop":
            break
        a = message[1]
        child.put(("echo", a, float(a.sum()), np.asfortranarray(np.outer(a, [1.0, 2.0, 3.0]))))
    child.put(("end",))
    child.finish_sending()


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_arrays_go_and_come_back_bit_for_bit():
    parent, child = channel.pair()
    pid = os.fork()
    if pid == 0:                                   # pragma: no cover - the forked process
        try:
            _echo(child)
        finally:
            os._exit(0)
    parent.keep()
    rng = np.random.default_rng(3)
    # from one value to 3.2 MB (three times the pipe), and a strided view (pickled in band)
    arrays = [rng.standard_normal(n) for n in (1, 10, 100_000, 400_000, 3)]
    arrays.append(rng.standard_normal((20, 30))[:, ::2].ravel())
    arrays.append(rng.standard_normal((40, 30))[:, ::3])
    for a in arrays:
        parent.put(("array", a))
    replies = [parent.get(timeout=10.0) for _ in arrays]
    parent.put(("stop",))
    assert parent.get(timeout=10.0) == ("end",)
    with pytest.raises(channel.Closed):            # the fork has ended its pipe
        parent.get(timeout=10.0)
    os.waitpid(pid, 0)
    parent.close()
    for a, (_, back, total, product) in zip(arrays, replies):
        assert back.shape == a.shape and np.array_equal(back, a)
        assert total == float(a.sum())
        assert product.flags.f_contiguous and np.array_equal(product, np.outer(a, [1.0, 2.0, 3.0]))


def test_a_quiet_end_gives_none_after_the_timeout():
    parent, _ = channel.pair()                     # (one process: the parent end holds all four)
    assert parent.get(timeout=0.01) is None
    assert parent.poll() == []
    parent.close()
