"""The raw record's buffers (rig/machine.py `_rows`): reused only while no view of them
is alive, so a kept result or block never changes, and the rows a streaming caller
gets with keep_raw=False are the rows of a run that keeps them, bit for bit."""
import numpy as np

from rig.commands import RigCommands
from rig.machine import CHUNK_RIG_S

#: a 12 s jog: three chunks of the loop (CHUNK_RIG_S = 5 s), the last one short
JOG_S = 12.0


def _jog(rig, delta, keep_raw=True, on_chunk=None):
    return rig.jog("SI", delta, JOG_S, on_chunk=on_chunk, keep_raw=keep_raw)


def test_streamed_rows_are_the_kept_rows_and_kept_blocks_stay_intact():
    """Two identical rigs (same noise seed) jog SI by -0.3 mm then +0.1 mm over 12 s:
    one keeps each segment's raw rows, the other streams them (keep_raw=False) to a
    subscriber that keeps every block without copying it. The streamed blocks, read
    after both jogs, are the kept rows to the bit (the chunk buffer was not reused
    under the kept blocks), and the streaming result's raw is the last row."""
    assert JOG_S > 2 * CHUNK_RIG_S
    keep, stream = RigCommands.create("fc"), RigCommands.create("fc")
    blocks = []
    kept = []
    for delta in (-3e-4, 1e-4):
        kept.append(_jog(keep, delta).raw.copy())
        res = _jog(stream, delta, keep_raw=False, on_chunk=lambda raw, rec: blocks.append(raw))
        assert res.raw.shape == (1, kept[-1].shape[1])
        assert res.raw.tobytes() == kept[-1][-1:].tobytes()
        assert res.ticks == len(kept[-1])
    streamed = np.vstack(blocks)
    assert len(blocks) >= 6
    assert streamed.tobytes() == np.vstack(kept).tobytes()


def test_a_dropped_result_frees_its_buffer_a_kept_one_is_never_overwritten():
    """The segment buffer is reused once the last result is dropped (the same array
    serves the next segment), while a result still held keeps its rows: the next
    segment writes elsewhere, and the held rows equal their copy to the bit."""
    rig = RigCommands.create("fc")
    first = _jog(rig, -2e-4)
    buf = id(rig.m._rec)
    rows = first.raw.copy()
    second = _jog(rig, 1e-4)                 # `first` still held: a new buffer
    assert id(rig.m._rec) != buf
    assert first.raw.tobytes() == rows.tobytes()
    assert not np.shares_memory(first.raw, second.raw)
    del first, second
    buf = id(rig.m._rec)
    third = _jog(rig, 1e-4)                  # nothing held: the same buffer again
    assert id(rig.m._rec) == buf
    assert len(third.raw) > 0
