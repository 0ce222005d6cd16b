"""boom_ros_toolkit.decimation: the live view's batches and their fields (no ROS)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from boom_ros_toolkit.decimation import (
    Batch,
    BlockBatcher,
    GridDecimator,
    batch_rows,
    field_reader,
)

MS = 1_000_000
BLOCK = 200 * MS


def _feed(b: BlockBatcher, grid: GridDecimator, stamps: list[int]) -> list[Batch]:
    out = []
    for t in stamps:
        if grid.due(t):
            out += b.add(t, (t * 1e-9, -t * 1e-9), grid.period_ns)
    return out


def _stamps(batch: Batch) -> list[int]:
    stamps, values = batch
    # each row is the sample's own values, in order: stamp (s) and its negative
    assert list(values) == [x for t in stamps for x in (t * 1e-9, -t * 1e-9)]
    return list(stamps)


def test_a_block_goes_out_with_its_last_sample() -> None:
    b, grid = BlockBatcher(BLOCK, 2), GridDecimator(20 * MS)
    out = _feed(b, grid, [k * MS // 2 for k in range(1200)])  # 0.6 s at 2 kHz, 50 Hz copy
    assert [_stamps(x) for x in out] == [[j * BLOCK + 20 * MS * i for i in range(10)]
                                         for j in range(3)]
    assert [x[0].typecode + x[1].typecode for x in out] == ["qd"] * 3  # ViewBatch's arrays
    assert b.pending == 0


def test_a_grid_that_does_not_divide_the_block_still_ends_each_block() -> None:
    b, grid = BlockBatcher(BLOCK, 2), GridDecimator(30 * MS)
    out = _feed(b, grid, [k * MS for k in range(0, 400)])
    # 0..180 in the first block (210 is past it), 210..390 in the second
    assert [_stamps(x) for x in out] == [[0, 30 * MS, 60 * MS, 90 * MS, 120 * MS, 150 * MS,
                                          180 * MS],
                                         [210 * MS, 240 * MS, 270 * MS, 300 * MS, 330 * MS,
                                          360 * MS, 390 * MS]]


def test_a_rate_below_one_per_block_sends_each_sample_alone() -> None:
    b, grid = BlockBatcher(BLOCK, 2), GridDecimator(500 * MS)  # 2 Hz
    out = _feed(b, grid, [k * 10 * MS for k in range(150)])
    assert [_stamps(x) for x in out] == [[0], [500 * MS], [1000 * MS]]


def test_stamps_that_jump_send_what_is_pending_first_and_flush_forces() -> None:
    b, grid = BlockBatcher(BLOCK, 2), GridDecimator(20 * MS)
    out = _feed(b, grid, [500 * MS, 520 * MS])  # pending in the block 400-600 ms
    assert out == [] and b.pending == 2
    out = _feed(b, grid, [0])  # a loop: back to 0
    assert [_stamps(x) for x in out] == [[500 * MS, 520 * MS]] and b.pending == 1
    forced = b.add(5 * MS, (5e-3, -5e-3), 20 * MS, flush=True)  # a state change: at once
    assert [_stamps(x) for x in forced] == [[0, 5 * MS]]
    assert [list(a) for a in b.take()] == [[], []]
    b.add(40 * MS, (1.0, 2.0), 20 * MS)
    b.clear()
    assert b.pending == 0 and [list(a) for a in b.take()] == [[], []]


def test_a_sample_of_the_wrong_width_or_not_numbers_and_bad_sizes_are_refused() -> None:
    b = BlockBatcher(BLOCK, 2)
    with pytest.raises(ValueError, match="a view sample of 3 values; this copy's samples "
                                         "have 2"):
        b.add(0, (1.0, 2.0, 3.0), 20 * MS)
    b.add(0, (1.0, 2.0), 20 * MS)
    with pytest.raises(TypeError):
        b.add(MS, (3.0, "x"), 20 * MS)  # type: ignore[arg-type]
    stamps, values = b.take()  # the refused samples left nothing behind
    assert list(stamps) == [0] and list(values) == [1.0, 2.0]
    with pytest.raises(ValueError, match="block_ns = 0"):
        BlockBatcher(0, 1)
    with pytest.raises(ValueError, match="width = 0"):
        BlockBatcher(BLOCK, 0)


def test_batch_rows_returns_the_samples_and_refuses_values_that_do_not_fit() -> None:
    assert batch_rows(2, [10, 20], [1.0, 2.0, 3.0, 4.0]) == [(10, [1.0, 2.0]),
                                                            (20, [3.0, 4.0])]
    assert batch_rows(3, [], []) == []
    with pytest.raises(ValueError, match="2 stamps and 3 values for 2 fields"):
        batch_rows(2, [10, 20], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="1 stamps and 0 values for 0 fields"):
        batch_rows(0, [10], [])


def test_field_reader_reads_fields_in_order_and_array_elements() -> None:
    msg = SimpleNamespace(a=1.5, b=-2.0, theta=[0.1, 0.2])
    assert field_reader(["b", "a"])(msg) == (-2.0, 1.5)
    assert field_reader(["a"])(msg) == (1.5,)
    got = field_reader(["a", "theta[1]", "theta[2]"])(msg)
    assert got[:2] == (1.5, 0.2) and math.isnan(got[2])  # past the array's end: NaN
    with pytest.raises(ValueError, match="no fields"):
        field_reader([])
