"""Tests of hybridplan.options: one validated value for every planning option."""

from __future__ import annotations

import dataclasses

import pytest

from hybridplan.options import PLANNERS, SPACES, Options, OptionsError


def test_defaults_are_valid_and_frozen():
    o = Options()
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.method = "pwl"  # type: ignore[misc]


def test_names_are_case_insensitive_and_stored_lower_case():
    o = Options(method="PWB", planner="RRTConnect", route="Graph", space="SE2")
    assert (o.method, o.planner, o.route, o.space) == ("pwb", "rrtconnect", "graph", "se2")


@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"method": "foo"}, "unknown method 'foo'"),
        ({"planner": "foo"}, "unknown planner 'foo'"),
        ({"seed": -5}, "seed must be an integer in [0, 2147483646] (got -5)"),
        ({"seed": 1.5}, "got 1.5"),
        ({"time_limit": 0}, "time_limit must be a number in (0, 3600] s (got 0)"),
        ({"time_limit": float("nan")}, "got nan"),
        ({"lam": -1.0}, "lambda must be a number in [0, 10000] (got -1.0)"),
        ({"lam": 1e30}, "got 1e+30"),
        ({"lookahead_distance": 0.0}, "lookahead_distance"),
        ({"deadline": float("inf")}, "deadline"),
        ({"track": "yes"}, "track must be true or false"),
    ],
)
def test_invalid_values_name_the_option_and_the_value(kw, needle):
    with pytest.raises(OptionsError) as e:
        Options(**kw)
    assert needle in str(e.value)


def test_all_unknown_names_are_reported_at_once_with_the_closest_name():
    with pytest.raises(OptionsError) as e:
        Options.from_mapping({"lamda": 1, "sed": 2})
    msg = str(e.value)
    assert "'lamda' (did you mean lambda?)" in msg and "'sed' (did you mean seed?)" in msg


def test_lambda_has_one_spelling_in_mappings_and_lam_as_the_attribute():
    assert Options.from_mapping({"lambda": 5}).lam == 5.0
    assert Options.build(None, **{"lambda": 5}).lam == 5.0
    assert Options.build(None, lam=5).lam == 5.0
    with pytest.raises(OptionsError, match="once"):
        Options.from_mapping({"lambda": 5, "lam": 4})


def test_build_overrides_an_options_value_even_with_a_default():
    o = Options(seed=5, method="pwl")
    assert Options.build(o, seed=0).seed == 0
    assert Options.build(o, seed=0).method == "pwl"
    assert Options.build(o) is o


def test_name_lists_match_the_route_planner():
    from hybridplan.routing import ompl_route

    assert set(PLANNERS) == set(ompl_route.PLANNERS)
    assert set(SPACES) == set(ompl_route.SPACES)


def test_result_options_round_trip(tmp_path):
    import hybridplan as hp

    w = hp.load_world("worlds/sparse.yaml")
    o = Options(route="graph", track=False, seed=3)
    d = hp.solve(w, o).options
    assert d["lambda"] == w.lam and d["seed"] == 3 and d["route"] == "graph"
    back = Options.from_mapping(d)
    assert back == dataclasses.replace(o, lam=w.lam)
