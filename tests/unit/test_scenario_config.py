"""Scenario files: built-ins load; bad input is rejected before simulating, naming the field."""

import textwrap

import pytest

from drake_flight.core.config import builtin_scenarios, load_scenario
from drake_flight.core.errors import ConfigError
from drake_flight.core.resources import MODELS_DIR
from drake_flight.multirotor.sdf import tilted_hexarotor, vehicle_sdf
from drake_flight.multirotor.vehicle import load_vehicle, star_vehicle, vehicle_to_yaml

NEEDS_MODEL_FILE = {"ironcub_mk1_hover_translate"}  # the URDF is not shipped


def test_builtin_scenarios_load_and_have_descriptions():
    names = builtin_scenarios()
    assert {
        "hexarotor_three_phase",
        "hexarotor_three_phase_ideal",
        "hexarotor_attitude_grid",
        "flying_humanoid_sim1",
        "flying_humanoid_sim2",
    } <= set(names)
    for name in set(names) - NEEDS_MODEL_FILE:
        scenario = load_scenario(name)
        assert scenario.description and scenario.name == name
    for name in NEEDS_MODEL_FILE:
        with pytest.raises(ConfigError, match="model_file: expected an existing URDF"):
            load_scenario(name)


def test_shipped_model_files_match_their_generator():
    assert (MODELS_DIR / "tilted_hexarotor.sdf").read_text() == vehicle_sdf(tilted_hexarotor())
    assert load_vehicle("tilted_hexarotor") == tilted_hexarotor()


def test_overrides_apply_with_the_same_checks():
    s = load_scenario(
        "hexarotor_three_phase",
        [
            "multirotor.controller.gains.k_pp=10",
            "multirotor.phases.1.reference_position_m=[2, 0, 1]",
        ],
    )
    assert s.section.controller.gains.k_pp == 10
    assert s.section.phases[1].reference_position_m == [2, 0, 1]
    with pytest.raises(ConfigError, match="k_pd.*positive gain"):
        load_scenario("hexarotor_three_phase", ["multirotor.controller.gains.k_pd=-1"])


def write(tmp_path, text, name="s.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


@pytest.mark.parametrize(
    "override,field,expected",
    [
        ("multirotor.controller.gains.k_ap=0", "multirotor.controller.gains.k_ap", "positive gain"),
        ("multirotor.initial_position_m=[0, 0]", "multirotor.initial_position_m", "3 finite"),
        (
            "multirotor.phases.0.zero_moment_direction=[0, 0, 2]",
            "multirotor.phases[0].zero_moment_direction",
            "unit vector",
        ),
        ("multirotor.phases.1.start_s=0", "multirotor.phases[1].start_s", "increasing"),
        (
            "multirotor.nonidealities.feedback_delay.delay_s=0.013",
            "multirotor.nonidealities.feedback_delay.delay_s",
            "multiple of controller.period_s",
        ),
        ("run.duration_s=-3", "run.duration_s", "positive, finite duration"),
        ("run.duration_s=.inf", "run.duration_s", "positive, finite duration"),
        ("run.log_period_s=0", "run.log_period_s", "positive period"),
        ("run.random_seed=-1", "run.random_seed", "integer in [0, 2^32)"),
        ("run.plant.time_step=-1", "run.plant.time_step", "time step"),
        (
            "run.simulator.integration_scheme=bogus",
            "run.simulator.integration_scheme",
            "runge_kutta3",
        ),
        (
            "run.visualization.publish_period=0",
            "run.visualization.publish_period",
            "positive period",
        ),
        (
            "multirotor.nonidealities.esc_quantization.bits=0",
            "multirotor.nonidealities.esc_quantization.bits",
            "integer in [1, 24]",
        ),
    ],
)
def test_bad_values_name_the_field(override, field, expected):
    with pytest.raises(ConfigError) as err:
        load_scenario("hexarotor_three_phase", [override])
    assert err.value.field == field
    assert expected in str(err.value)


def test_unknown_key_is_an_error(tmp_path):
    path = write(
        tmp_path,
        """
        run: {duration_s: 3}
        multirotor:
          controller: {gains: {k_pp: 1, kpd_typo: 2}}
        """,
    )
    with pytest.raises(ConfigError, match="kpd_typo"):
        load_scenario(path)
    path = write(
        tmp_path,
        """
        multirotor:
          duration_s: 3
        """,
    )  # the run block's keys belong under run:
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    assert err.value.field == "multirotor.duration_s"
    path = write(
        tmp_path,
        """
        run: {duration: 3}
        multirotor: {}
        """,
    )
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    assert err.value.field == "run.duration" and "duration_s" in str(err.value)


def test_exactly_one_paper_section(tmp_path):
    with pytest.raises(ConfigError, match="exactly one paper section of: .*multirotor"):
        load_scenario(write(tmp_path, "name: empty\n"))
    with pytest.raises(ConfigError, match="exactly one paper section"):
        load_scenario(write(tmp_path, "multirotor: {}\nbalancing: {}\n", "two.yaml"))


def test_user_vehicle_yaml_with_rejected_geometry(tmp_path):
    """A coplanar quadrotor with all rotors CCW violates Assumption 1 (no yaw at zero force)."""
    quad = star_vehicle(n=4, alpha_rad=0.0, beta_rad=0.0, name="bad_quad")
    for r in quad.rotors:
        r.spin = "CCW"
    vehicle = write(tmp_path, vehicle_to_yaml(quad), "bad_quad.yaml")
    with pytest.raises(ConfigError, match=r"vehicle.rotors: expected .*Assumption 1"):
        load_scenario("hexarotor_three_phase", [f"multirotor.vehicle={vehicle}"])


def test_user_quadrotor_needs_a_reachable_zero_moment_direction(tmp_path):
    quad = star_vehicle(n=4, alpha_rad=0.0, beta_rad=0.0, name="quad")
    vehicle = write(tmp_path, vehicle_to_yaml(quad), "quad.yaml")
    # Phase 1 (d* = e3) is fine for a coplanar quadrotor; phase 2's tilted d* is not.
    with pytest.raises(ConfigError) as err:
        load_scenario("hexarotor_three_phase", [f"multirotor.vehicle={vehicle}"])
    assert err.value.field == "multirotor.phases[1].zero_moment_direction"
    assert "zero-moment direction of this vehicle" in str(err.value)


def test_user_vehicle_with_tilted_axes_as_unit_vectors(tmp_path):
    """Rotors given by axis instead of tilt angles, any n >= 4 (here 8)."""
    v = star_vehicle(n=8, alpha_rad=0.2, beta_rad=0.1, name="octo")
    from drake_flight.multirotor.vehicle import rotor_spin_axis

    for r in v.rotors:
        r.axis = [float(a) for a in rotor_spin_axis(r)]
        r.tilt_rad = []
    path = write(tmp_path, vehicle_to_yaml(v), "octo.yaml")
    s = load_scenario("hexarotor_three_phase", [f"multirotor.vehicle={path}"])
    assert len(s.resolve().vehicle.rotors) == 8


def test_did_you_mean_suggests_a_close_name_or_the_names_a_shortened_one_begins():
    from drake_flight.core.config import did_you_mean

    names = ["hexarotor_three_phase", "hexarotor_rotor_loss", "balancing_one_foot_stable"]
    assert did_you_mean("hexarotor_three_phas", names) == " (did you mean hexarotor_three_phase?)"
    assert did_you_mean("hexarotr", names) == (
        " (did you mean hexarotor_three_phase or hexarotor_rotor_loss?)"
    )
    assert did_you_mean("zzz", names) == ""


def test_a_papers_first_build_says_its_kernels_compile_once(tmp_path, monkeypatch, caplog):
    """With no machine code cached for a paper's kernels (a fresh install), the first build
    in a process logs one line naming the paper and the cache; a cache holding them, none."""
    import logging

    import drake_flight.multirotor.kernels  # noqa: F401  (registers its kernels)
    from drake_flight.core import kernels

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(kernels, "_ANNOUNCED", set())
    with caplog.at_level(logging.WARNING, logger="drake_flight"):
        kernels.announce_compiling(["multirotor"])
        kernels.announce_compiling(["multirotor"])  # once per process
    lines = [r.getMessage() for r in caplog.records if r.name == "drake_flight"]
    assert len(lines) == 1 and "multirotor kernels" in lines[0] and str(tmp_path) in lines[0]
    for name in kernels.KERNELS["multirotor"]:  # as numba names its cache index files
        (tmp_path / f"kernels.{name}-1.py311.nbi").write_text("")
    caplog.clear()
    monkeypatch.setattr(kernels, "_ANNOUNCED", set())
    kernels.announce_compiling(["multirotor"])
    assert not [r for r in caplog.records if r.name == "drake_flight"]
