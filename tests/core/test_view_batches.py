"""boom_sensors.decimation.BlockBatcher and split_batch: the live view's batches (no ROS)."""

from __future__ import annotations

import pytest

from boom_sensors.decimation import BlockBatcher, GridDecimator, split_batch

MS = 1_000_000
BLOCK = 200 * MS


def _feed(b: BlockBatcher, grid: GridDecimator, stamps: list[int]) -> list[tuple[int, list]]:
    out = []
    for t in stamps:
        if grid.due(t):
            out += b.add(t, t.to_bytes(8, "little"), grid.period_ns)
    return out


def _stamps(batch: tuple[int, list[bytes]]) -> list[int]:
    return [int.from_bytes(r, "little") for r in batch[1]]


def test_a_block_goes_out_with_its_last_sample() -> None:
    b, grid = BlockBatcher(BLOCK), GridDecimator(20 * MS)
    out = _feed(b, grid, [k * MS // 2 for k in range(1200)])  # 0.6 s at 2 kHz, 50 Hz copy
    assert [_stamps(x) for x in out] == [[j * BLOCK + 20 * MS * i for i in range(10)]
                                         for j in range(3)]
    assert [x[0] for x in out] == [j * BLOCK + 180 * MS for j in range(3)]  # newest sample
    assert b.pending == 0


def test_a_grid_that_does_not_divide_the_block_still_ends_each_block() -> None:
    b, grid = BlockBatcher(BLOCK), GridDecimator(30 * MS)
    out = _feed(b, grid, [k * MS for k in range(0, 400)])
    # 0..180 in the first block (210 is past it), 210..390 in the second
    assert [_stamps(x) for x in out] == [[0, 30 * MS, 60 * MS, 90 * MS, 120 * MS, 150 * MS,
                                          180 * MS],
                                         [210 * MS, 240 * MS, 270 * MS, 300 * MS, 330 * MS,
                                          360 * MS, 390 * MS]]


def test_a_rate_below_one_per_block_sends_each_sample_alone() -> None:
    b, grid = BlockBatcher(BLOCK), GridDecimator(500 * MS)  # 2 Hz
    out = _feed(b, grid, [k * 10 * MS for k in range(150)])
    assert [_stamps(x) for x in out] == [[0], [500 * MS], [1000 * MS]]


def test_stamps_that_jump_send_what_is_pending_first_and_flush_forces() -> None:
    b, grid = BlockBatcher(BLOCK), GridDecimator(20 * MS)
    out = _feed(b, grid, [500 * MS, 520 * MS])  # pending in the block 400-600 ms
    assert out == [] and b.pending == 2
    out = _feed(b, grid, [0])  # a loop: back to 0
    assert [_stamps(x) for x in out] == [[500 * MS, 520 * MS]] and b.pending == 1
    forced = b.add(5 * MS, b"x" * 8, 20 * MS, flush=True)  # a state change: at once
    assert [x[0] for x in forced] == [5 * MS] and len(forced[0][1]) == 2
    assert b.take() == (0, [])
    b.add(40 * MS, b"y", 20 * MS)
    b.clear()
    assert b.pending == 0 and b.take() == (0, [])
    with pytest.raises(ValueError, match="block_ns = 0"):
        BlockBatcher(0)


def test_split_batch_returns_the_samples_and_refuses_sizes_that_do_not_add_up() -> None:
    assert split_batch([2, 3], b"abcde") == [b"ab", b"cde"]
    assert split_batch([], b"") == []
    with pytest.raises(ValueError, match="5 bytes with sample sizes adding up to 4"):
        split_batch([1, 3], b"abcde")
    with pytest.raises(ValueError, match="each must be > 0"):
        split_batch([0, 5], b"abcde")
