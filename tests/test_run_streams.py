"""symctl.streams.RunStreams: one random stream per run, against numpy's own SeedSequence.spawn
(the reference: run r of family f is the r-th child of the f-th child of the seed's sequence), and
a run's draws independent of the batch it is drawn in."""

from __future__ import annotations

import numpy as np
import pytest

from symctl import errors
from symctl.errors import InputError, ShapeError
from symctl.streams import BLOCK, RunStreams


def reference_generator(seed, family, run):
    """Run ``run``'s generator of ``family`` through numpy's public spawn API only."""
    ss = np.random.SeedSequence(seed)
    for f in (*family, run):
        ss = ss.spawn(f + 1)[f]
    return np.random.Generator(np.random.PCG64(ss))


@pytest.mark.parametrize("seed, family, runs", [(0, (), [0, 1, 2]), (7, (0, 3), [5, 9]), (2**40, (1,), [0]),
                                                (3, (2, 0, 1), [4, 2, 7])])
def test_row_b_is_run_b_s_reference_stream(seed, family, runs):
    s = RunStreams(seed, runs, family)
    got = np.concatenate([s.random((len(runs), 5)), s.random((len(runs), 2, 3)).reshape(len(runs), -1)], axis=1)
    want = np.stack([reference_generator(seed, family, r).random(11) for r in runs])
    assert np.array_equal(got, want)


def test_draws_crossing_blocks_continue_the_run_s_sequence():
    s = RunStreams(1, range(3))
    sizes = [BLOCK - 3, 7, 2 * BLOCK + 1, 5]
    got = np.concatenate([s.random((3, m)) for m in sizes], axis=1)
    want = np.stack([reference_generator(1, (), r).random(sum(sizes)) for r in range(3)])
    assert np.array_equal(got, want)


def test_out_is_filled_with_the_same_numbers_as_a_returned_draw():
    a, b = RunStreams(4, [1, 2]), RunStreams(4, [1, 2])
    out = np.empty((2, 3, 4))
    assert a.random(out=out) is out and np.array_equal(out, b.random((2, 3, 4)))


def test_normals_are_the_run_s_generator_s_normals():
    s = RunStreams(5, [0, 3])
    got = s.standard_normal((2, 6))
    want = np.stack([reference_generator(5, (), r).standard_normal(BLOCK)[:6] for r in (0, 3)])
    assert np.array_equal(got, want)


def test_uniform_and_normal_scale_the_standard_draws():
    a, b = RunStreams(6, range(2)), RunStreams(6, range(2))
    u = a.uniform(-2.0, 3.0, size=(2, 4))
    n = a.normal(1.0, 0.5, size=(2, 3))
    assert np.allclose(u, -2.0 + 5.0 * b.random((2, 4)), rtol=0, atol=1e-15)
    assert np.allclose(n, 1.0 + 0.5 * b.standard_normal((2, 3)), rtol=0, atol=1e-15)


def test_integers_are_the_floor_of_scaled_uniforms_inside_their_range():
    a, b = RunStreams(8, range(4)), RunStreams(8, range(4))
    k = a.integers(1, 3, size=(4, 2000))
    u = b.random((4, 2000))
    counts = np.bincount(k.ravel(), minlength=3)
    assert k.dtype == np.int64
    assert np.array_equal(k, 1 + np.floor(2 * u).astype(np.int64))
    assert k.min() == 1
    assert k.max() == 2
    assert abs(counts[1] / k.size - 0.5) < 0.02


def test_integers_with_one_bound_start_at_zero_and_never_reach_high():
    k = RunStreams(9, range(2)).integers(7, size=(2, 5000))
    assert k.min() == 0
    assert k.max() == 6
    assert len(np.unique(k)) == 7


def _mixed_draws(s):
    B = s.runs
    return np.concatenate([s.random((B, 3)), s.standard_normal((B, 2)), s.integers(0, 5, size=(B, 4)).astype(float),
                           s.uniform(0, 2, size=(B, BLOCK + 2)), s.standard_normal((B, BLOCK)),
                           s.random((B, 1))], axis=1)


def test_a_run_draws_the_same_numbers_alone_in_a_chunk_or_in_the_whole_batch():
    whole = _mixed_draws(RunStreams(11, range(6), (0, 2)))
    chunks = np.concatenate([_mixed_draws(RunStreams(11, range(0, 4), (0, 2))),
                             _mixed_draws(RunStreams(11, range(4, 6), (0, 2)))])
    alone = _mixed_draws(RunStreams(11, [3], (0, 2)))
    assert np.array_equal(whole, chunks)
    assert np.array_equal(whole[3], alone[0])


def test_the_order_of_the_runs_in_the_batch_does_not_matter():
    a = _mixed_draws(RunStreams(12, [0, 1, 2]))
    b = _mixed_draws(RunStreams(12, [2, 0, 1]))
    assert np.array_equal(a[[2, 0, 1]], b)


def test_spawned_families_are_the_named_families_and_differ_from_each_other():
    kids = RunStreams(13, [0, 1], (4,)).spawn(2)
    same = RunStreams(13, [0, 1], (4, 1))
    x0, x1 = kids[0].random((2, 5)), kids[1].random((2, 5))
    assert [k.family for k in kids] == [(4, 0), (4, 1)]
    assert np.array_equal(x1, same.random((2, 5)))
    assert not np.allclose(x0, x1)


def test_different_seeds_runs_and_families_give_different_numbers():
    base = RunStreams(0, [0]).random((1, 8))
    assert not np.allclose(base, RunStreams(1, [0]).random((1, 8)))
    assert not np.allclose(base, RunStreams(0, [1]).random((1, 8)))
    assert not np.allclose(base, RunStreams(0, [0], (0,)).random((1, 8)))


def test_a_count_means_runs_zero_to_count_minus_one():
    assert np.array_equal(RunStreams(3, 4).random((4, 3)), RunStreams(3, range(4)).random((4, 3)))


@pytest.mark.parametrize("size", [None, (3, 2), 3, ()])
def test_a_draw_whose_first_axis_is_not_the_batch_is_refused(size):
    s = RunStreams(0, [0, 1])
    with pytest.raises((InputError, ShapeError)) as raised:
        s.random(size)
    assert raised.value.field == "random size"


@pytest.mark.parametrize("runs", [0, -1, True, 1.5, [], [1, 1], [-1, 2], [[0, 1]], "ab", [0.5, 1.0]])
def test_bad_runs_are_named(runs):
    with pytest.raises(InputError) as raised:
        RunStreams(0, runs)
    assert raised.value.field == "runs"


@pytest.mark.parametrize("seed", [-1, 1.0, True, "0", None])
def test_bad_seeds_are_named(seed):
    with pytest.raises(InputError) as raised:
        RunStreams(seed, 2)
    assert raised.value.field == "seed"


@pytest.mark.parametrize("family", [(-1,), (True,), (1.0,), ("a",)])
def test_bad_families_are_named(family):
    with pytest.raises(InputError) as raised:
        RunStreams(0, 2, family)
    assert raised.value.field == "family"


def test_bad_draw_arguments_are_named():
    s = RunStreams(0, 2)
    errors = []
    for call in (lambda: s.integers(3, 3, size=(2, 1)), lambda: s.random((2, 1), dtype=np.float32),
                 lambda: s.random(out=np.empty((2, 2), dtype=np.float32)), lambda: s.spawn(-1)):
        with pytest.raises(InputError) as e:
            call()
        errors.append(str(e.value).split(":")[0])
    assert errors == ["integers(low, high)", "dtype", "out", "n_children"]


def test_spawning_no_child_gives_an_empty_list():
    assert RunStreams(0, 2).spawn(0) == []


def test_normal_scales_per_entry_broadcast():
    a, b = RunStreams(14, range(2)), RunStreams(14, range(2))
    n = a.normal(0.0, np.array([1.0, 10.0]), size=(2, 2))
    assert np.array_equal(n, np.array([1.0, 10.0]) * b.standard_normal((2, 2)))


def test_integer_bounds_may_be_numpy_integers_and_arrays():
    a, b = RunStreams(15, range(2)), RunStreams(15, range(2))
    k = a.integers(np.int32(2), np.array([5, 9]), size=(2, 2))
    u = b.random((2, 2))
    assert np.array_equal(k, 2 + np.floor(u * np.array([3.0, 7.0])).astype(np.int64))


@pytest.mark.parametrize("n", [1.5, True, "2", -1])
def test_a_bad_number_of_children_is_named(n):
    with pytest.raises(InputError) as raised:
        RunStreams(0, 2).spawn(n)
    assert raised.value.field == "n_children"


@pytest.mark.parametrize("runs, text", [(range(3, 7), "RunStreams(seed=5, runs 3..6, family=(1,))"),
                                        (range(4, 6), "RunStreams(seed=5, runs 4..5, family=(1,))"),
                                        ([4, 2], "RunStreams(seed=5, runs [4, 2], family=(1,))"),
                                        ([9], "RunStreams(seed=5, runs [9], family=(1,))")])
def test_the_repr_names_the_seed_the_runs_and_the_family(runs, text):
    assert repr(RunStreams(5, runs, (1,))) == text


def test_the_float64_dtype_may_be_named_in_any_spelling():
    a, b = RunStreams(16, 2), RunStreams(16, 2)
    assert np.array_equal(a.random((2, 3), dtype="float64"), b.random((2, 3)))
    assert np.array_equal(a.random((2, 1), dtype=np.dtype("f8")), b.random((2, 1)))


def test_integers_never_reach_high_even_for_the_largest_uniform(monkeypatch):
    s = RunStreams(0, 1)
    monkeypatch.setattr(s, "_draw", lambda kind, shape: np.full(shape, 1.0 - 2.0**-53))
    assert [int(s.integers(0, m, size=(1, 1))[0, 0]) for m in (1, 2, 3, 4, 7, 2**20 + 1)] == \
        [0, 1, 2, 3, 6, 2**20]


def test_a_draw_that_empties_the_buffer_exactly_draws_no_block_early():
    """The generator's uniform and normal blocks interleave in the order they are needed."""
    s = RunStreams(17, [2])
    u = np.concatenate([s.random((1, 5)), s.random((1, BLOCK - 5))], axis=1)
    n = s.standard_normal((1, 3))
    g = reference_generator(17, (), 2)
    assert np.array_equal(u[0], g.random(BLOCK))
    assert np.array_equal(n[0], g.standard_normal(BLOCK)[:3])


def test_a_refill_draws_only_the_blocks_it_needs():
    s = RunStreams(18, [0])
    u = np.concatenate([s.random((1, 5)), s.random((1, BLOCK))], axis=1)
    n = s.standard_normal((1, 2))
    g = reference_generator(18, (), 0)
    assert np.array_equal(u[0], g.random(2 * BLOCK)[:BLOCK + 5])
    assert np.array_equal(n[0], g.standard_normal(BLOCK)[:2])


def test_a_single_run_and_a_one_element_draw_work():
    s, g = RunStreams(19, 1), reference_generator(19, (), 0)
    assert np.array_equal(s.random((1,)), g.random(1))


def test_uniform_and_normal_default_to_the_unit_interval_and_the_standard_normal():
    a, b = RunStreams(20, 2), RunStreams(20, 2)
    assert np.array_equal(a.uniform(size=(2, 3)), b.random((2, 3)))
    assert np.array_equal(a.normal(size=(2, 3)), b.standard_normal((2, 3)))


# -- what numpy's Generator refuses, refused by name -----------------------------------------------

def _streams():
    from symctl.streams import RunStreams

    return RunStreams(0, 3)


@pytest.mark.parametrize("low, high, field", [(np.nan, 1.0, "uniform low"), (0.0, np.inf, "uniform high"),
                                              (1.0, 0.0, "uniform(low, high)"), (-1e308, 1e308, "uniform(low, high)"),
                                              ([0.0, np.nan], 1.0, "uniform low"), ("0", 1.0, "uniform low")])
def test_uniform_refuses_bounds_numpy_refuses(low, high, field):
    with pytest.raises(errors.InputError) as exc:
        _streams().uniform(low, high, (3, 2))
    assert exc.value.field == field


@pytest.mark.parametrize("loc, scale, field", [(0.0, -1.0, "normal scale"), (0.0, np.nan, "normal scale"),
                                               (np.inf, 1.0, "normal loc"), (0.0, [1.0, -0.5], "normal scale")])
def test_normal_refuses_a_negative_or_non_finite_scale(loc, scale, field):
    with pytest.raises(errors.InputError) as exc:
        _streams().normal(loc, scale, (3, 2))
    assert exc.value.field == field


@pytest.mark.parametrize("size, error", [((3, -1), errors.ShapeError), (2.5, errors.InputError),
                                         ((3, 2.0), errors.InputError), ((3, True), errors.InputError),
                                         ("3", errors.InputError)])
def test_a_negative_or_non_integer_size_is_refused(size, error):
    with pytest.raises(error) as exc:
        _streams().random(size)
    assert exc.value.field == "random size"


def test_array_bounds_broadcast_as_numpy_s():
    from symctl.streams import RunStreams

    a = RunStreams(4, 3).uniform([0.0, 1.0], [1.0, 3.0], (3, 2))
    u = RunStreams(4, 3).random((3, 2))
    np.testing.assert_array_equal(a, np.array([0.0, 1.0]) + np.array([1.0, 2.0]) * u)


def test_a_normal_with_a_zero_scale_is_its_mean():
    np.testing.assert_array_equal(_streams().normal(2.0, 0.0, (3, 2)), np.full((3, 2), 2.0))


@pytest.mark.parametrize("runs", [range(2**63 - 1, 2**63 + 1), [2**64], [0, 2**63]])
def test_run_indices_beyond_64_bits_are_named(runs):
    from symctl.streams import RunStreams

    with pytest.raises(errors.InputError) as exc:
        RunStreams(0, runs)
    assert exc.value.field == "runs"


def test_the_largest_run_index_is_accepted():
    from symctl.streams import MAX_RUN, RunStreams

    assert RunStreams(0, [MAX_RUN]).random((1, 2)).shape == (1, 2)


@pytest.mark.parametrize("first_run", [2**63, 2**63 - 1, 2**70])
def test_simulate_names_a_first_run_beyond_64_bits(first_run):
    from helpers import robot

    from symctl.control import PID
    from symctl.sim import simulate
    from symctl.traj import multi_step

    with pytest.raises(errors.InputError) as exc:
        simulate(robot("planar2dof"), PID(2, 1.0, 0.0, 0.0, 0.01), multi_step([[0.0, 0.0]], [0.05], 0.01), runs=2,
                 first_run=first_run)
    assert exc.value.field == "first_run"
    assert exc.value.value == first_run


def test_a_negative_normal_scale_names_its_value_and_what_was_expected():
    with pytest.raises(errors.InputError) as exc:
        _streams().normal(0.0, [1.0, -0.5], (3, 2))
    assert exc.value.value == [1.0, -0.5]
    assert exc.value.expected == "a non-negative standard deviation"


def test_reversed_uniform_bounds_name_both_and_what_was_expected():
    with pytest.raises(errors.InputError) as exc:
        _streams().uniform([1.0, 0.0], [0.0, 1.0], (3, 2))
    assert exc.value.value == ([1.0, 0.0], [0.0, 1.0])
    assert exc.value.expected == "low <= high with a finite width high - low"


def test_a_non_finite_bound_names_its_value():
    with pytest.raises(errors.InputError) as exc:
        _streams().uniform(0.0, [1.0, np.inf], (3, 2))
    assert exc.value.value == [1.0, np.inf]
    assert exc.value.expected == "finite numbers"


def test_a_negative_size_names_the_shape():
    with pytest.raises(errors.ShapeError) as exc:
        _streams().standard_normal((3, -2))
    assert exc.value.field == "standard_normal size"
    assert exc.value.value == (3, -2)
    assert exc.value.expected == "non-negative dimensions"


def test_check_first_run_names_the_batch_size_in_its_expectation():
    from symctl.streams import MAX_RUN, check_first_run

    with pytest.raises(errors.InputError) as exc:
        check_first_run(MAX_RUN, 2)
    assert exc.value.field == "first_run"
    assert exc.value.value == MAX_RUN
    assert "2 runs" in exc.value.expected
    assert check_first_run(MAX_RUN, 1) == MAX_RUN
    assert check_first_run(np.int64(3), 5) == 3


@pytest.mark.parametrize("first_run", [-1, True, 2.0, "0", None])
def test_check_first_run_refuses_what_is_not_a_run_index(first_run):
    from symctl.streams import check_first_run

    with pytest.raises(errors.InputError) as exc:
        check_first_run(first_run, 1)
    assert exc.value.field == "first_run"
    assert exc.value.expected == "a non-negative integer run index"


def test_an_overflowing_uniform_width_is_refused_without_a_runtime_warning():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(errors.InputError) as exc:
            _streams().uniform(-1e308, 1e308, (3, 2))
    assert exc.value.field == "uniform(low, high)"


def _whole_block_reference(seed, run, draws):
    """Run ``run``'s numbers as whole blocks give them: each kind's values come from blocks of
    BLOCK values drawn from the run's generator when that kind first needs them."""
    from symctl.streams import BLOCK

    g = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(run,))))
    ahead = {"uniform": np.empty(0), "normal": np.empty(0)}
    out = []
    for kind, m in draws:
        while ahead[kind].size < m:
            block = g.random(BLOCK) if kind == "uniform" else g.standard_normal(BLOCK)
            ahead[kind] = np.concatenate([ahead[kind], block])
        out.append(ahead[kind][:m])
        ahead[kind] = ahead[kind][m:]
    return out


@pytest.mark.parametrize("trial", range(6))
def test_blocks_drawn_lazily_give_the_numbers_of_whole_blocks(trial):
    from symctl.streams import RunStreams

    rng = np.random.default_rng(trial)
    draws = [(("uniform", "normal")[int(rng.integers(0, 2))], int(rng.choice([1, 3, 700, 4095, 4096, 5000])))
             for _ in range(8)]
    streams = RunStreams(trial, [2, 9])
    got = [streams.random((2, m)) if kind == "uniform" else streams.standard_normal((2, m)) for kind, m in draws]
    for row, run in enumerate((2, 9)):
        want = _whole_block_reference(trial, run, draws)
        assert all(np.array_equal(g[row], w) for g, w in zip(got, want))


def test_a_small_draw_of_many_runs_does_not_draw_a_whole_block():
    """200000 runs drawing 3 normals hold 3 values each, not a block of 4096 (6.5 GB)."""
    from symctl.streams import BLOCK, RunStreams

    streams = RunStreams(0, 200000)
    z = streams.standard_normal((200000, 3))
    buf = streams._buf["normal"]
    assert z.shape == (200000, 3)
    assert buf.data.shape[1] == 0
    assert buf.open_left == BLOCK - 3
