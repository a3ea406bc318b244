"""Campaign schema: one YAML file says how to draw trial ``i`` (SPEC sections 9-10).

Loaded with ``yaml_load_typed`` and checked with the scenario's rules: unknown keys,
wrong types and out-of-range values raise :class:`~drake_push.errors.ConfigError`
naming the dotted key. Named campaigns live in ``diagrams/campaigns/<name>.yaml``.

A trial starts from ``base_scenario``. With ``generator.enabled`` its task, object,
friction and robot count are replaced by random ones (:mod:`drake_push.campaign.generator`);
then every entry of ``perturbations`` sets one scenario field, e.g. ``truth.mass``
drawn relative to the nominal ``object.mass``.
"""

import math
from dataclasses import dataclass, field
from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed

from drake_push.errors import ConfigError
from drake_push.scenario import DIAGRAMS_DIR, load_typed, resolve_yaml_path

CAMPAIGNS_DIR = DIAGRAMS_DIR / "campaigns"
DISTRIBUTIONS = ("uniform", "normal", "disc", "constant")
MODES = ("relative", "absolute")
PATH_KINDS = ("bspline", "arc", "s_curve", "straight")

# Fields a perturbation may set, and for ``relative`` the nominal value it scales.
PERTURBABLE = {
    "truth.mass": "object.mass",
    "truth.inertia": "object.inertia",
    "truth.object_floor": "friction.object_floor",
    "truth.robot_object": "friction.robot_object",
    "truth.com_offset": None,  # a 2-vector in B [m]: distribution disc (or absolute)
    "truth.floor_patches.size": None,  # [m]
    "truth.floor_patches.spread": None,  # [-]
    "controller.pose_noise_position": None,  # [m]
    "controller.pose_noise_orientation": None,  # [rad]
    "controller.pose_delay": None,  # [s]
    "controller.pose_rate": None,  # [Hz]
}


@dataclass
class Perturbation:
    """One drawn scenario field.

    ``uniform``: ``u ~ U(low, high)``; ``normal``: ``u ~ N(mean, std)``; ``disc`` (for
    ``truth.com_offset``): a point uniform in the disc of radius ``high``; ``constant``:
    ``u = mean``. ``relative`` sets ``nominal (1 + u)`` (the nominal named in
    :data:`PERTURBABLE`), ``absolute`` sets ``u``.
    """

    field: str = ""  # dotted scenario key, one of PERTURBABLE
    distribution: str = "uniform"  # uniform | normal | disc | constant
    mode: str = "relative"  # relative | absolute
    low: float = 0.0  # uniform: lower bound [field unit, or - when relative]
    high: float = 0.0  # uniform: upper bound; disc: radius
    mean: float = 0.0  # normal: mean; constant: the value
    std: float = 0.0  # normal: standard deviation


@dataclass
class Range:
    """A closed interval ``[low, high]`` drawn uniformly."""

    low: float = 0.0
    high: float = 0.0


@dataclass
class GeneratorConfig:
    """Random tasks: smooth paths, object, friction and team (replaces those sections)."""

    enabled: bool = False  # false = keep the base scenario's task, object and robots
    path_kinds: list[str] = field(default_factory=lambda: list(PATH_KINDS))  # drawn evenly
    path_length: Range = field(default_factory=lambda: Range(0.6, 1.6))  # [m]
    mean_speed: Range = field(default_factory=lambda: Range(0.02, 0.06))  # [m/s]
    min_turn_radius: float = 0.4  # smallest radius of curvature of a path [m]
    max_turn: float = 2.0  # largest total heading change of a path [rad]
    semi_axes: Range = field(default_factory=lambda: Range(0.15, 0.30))  # a >= b, both [m]
    mass: Range = field(default_factory=lambda: Range(0.2, 0.6))  # [kg]; J = m (a^2 + b^2) / 4
    object_floor: Range = field(default_factory=lambda: Range(0.3, 0.8))  # mu_f [-]
    robot_object: Range = field(default_factory=lambda: Range(0.15, 0.4))  # mu [-]
    robots: list[int] = field(default_factory=lambda: [2, 3, 4])  # robot counts, drawn evenly
    # object outlines, drawn evenly: ellipse (semi-axes from semi_axes), rectangle (half
    # sides from semi_axes), polygon (3-8 corners on such an ellipse); sharp corners
    shapes: list[str] = field(default_factory=lambda: ["ellipse"])


@dataclass
class SuccessConfig:
    """When a trial succeeds (SPEC section 9)."""

    max_rms_position_error: float = 0.02  # [m]
    max_position_error: float = 0.05  # [m]
    min_contact_fraction: float = 0.95  # each robot in contact this share of the task [-]
    trackable_plan_rms: float = 0.01  # a plan is trackable at or below this RMS [m]


@dataclass
class CampaignConfig:
    """A campaign: how to draw and judge trial ``i``."""

    name: str = ""  # short identifier
    description: str = ""  # free text, shown in the report
    base_scenario: str = ""  # a scenario name in diagrams/ or a path
    trials: int = 100  # number of trials [-]
    seed: int = 0  # trial i draws from numpy's default_rng([seed, i]) [-]
    generator: GeneratorConfig = field(default_factory=GeneratorConfig)
    perturbations: list[Perturbation] = field(default_factory=list)
    success: SuccessConfig = field(default_factory=SuccessConfig)
    settle_time: float = 1.0  # simulated after the task ends [s]


def campaign_names() -> list[str]:
    return sorted(p.stem for p in CAMPAIGNS_DIR.glob("*.yaml"))


def resolve_campaign_path(name_or_path: str) -> Path:
    """A campaign name in ``diagrams/campaigns/`` or a path to a YAML file."""
    return resolve_yaml_path("campaign", CAMPAIGNS_DIR, name_or_path)


def load_campaign(name_or_path: str | None = None, *, data: str | None = None) -> CampaignConfig:
    """Loads and validates a campaign from a name, a path, or a YAML string ``data``."""
    path = None
    if data is None:
        path = resolve_campaign_path(name_or_path)
        data = path.read_text()
    campaign = load_typed(CampaignConfig, data, "campaign")
    if path is not None and not campaign.name:
        campaign.name = path.stem
    validate_campaign(campaign, base_dir=path.parent if path is not None else None)
    return campaign


def dump_campaign(campaign: CampaignConfig) -> str:
    return yaml_dump_typed(campaign)


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _range(name: str, r: Range, low: float, high: float, unit: str) -> None:
    if not (_finite(r.low) and _finite(r.high) and low <= r.low <= r.high <= high):
        raise ConfigError(
            name,
            f"must satisfy {low:g} <= low <= high <= {high:g} {unit}, got [{r.low}, {r.high}]",
        )


def validate_campaign(c: CampaignConfig, base_dir: Path | None = None) -> None:
    """Range checks; raises :class:`ConfigError` naming the key."""
    from drake_push.scenario import load_scenario

    if not c.base_scenario:
        raise ConfigError("base_scenario", "must name a scenario (e.g. paper_bspline_3)")
    base = c.base_scenario
    if base_dir is not None and base.endswith((".yaml", ".yml")) and not Path(base).is_absolute():
        candidate = base_dir / base
        if candidate.is_file():
            c.base_scenario = base = str(candidate)
    try:
        load_scenario(base)
    except ConfigError as error:
        raise ConfigError("base_scenario", str(error)) from None
    if not (isinstance(c.trials, int) and c.trials >= 1):
        raise ConfigError("trials", f"must be an integer >= 1, got {c.trials}")
    if not (isinstance(c.seed, int) and c.seed >= 0):
        raise ConfigError("seed", f"must be an integer >= 0, got {c.seed}")
    if not (_finite(c.settle_time) and c.settle_time >= 0):
        raise ConfigError("settle_time", f"must be >= 0 s, got {c.settle_time}")
    g = c.generator
    if g.enabled:
        if not g.path_kinds:
            raise ConfigError("generator.path_kinds", f"must list some of {', '.join(PATH_KINDS)}")
        for i, kind in enumerate(g.path_kinds):
            if kind not in PATH_KINDS:
                raise ConfigError(
                    f"generator.path_kinds[{i}]",
                    f"must be one of {', '.join(PATH_KINDS)}, got '{kind}'",
                )
        _range("generator.path_length", g.path_length, 0.05, 20.0, "m")
        _range("generator.mean_speed", g.mean_speed, 1e-3, 1.0, "m/s")
        _range("generator.semi_axes", g.semi_axes, 0.01, 2.0, "m")
        _range("generator.mass", g.mass, 1e-3, 100.0, "kg")
        _range("generator.object_floor", g.object_floor, 0.01, 2.0, "")
        _range("generator.robot_object", g.robot_object, 0.0, 2.0, "")
        if not (_finite(g.min_turn_radius) and g.min_turn_radius > 0):
            raise ConfigError(
                "generator.min_turn_radius", f"must be > 0 m, got {g.min_turn_radius}"
            )
        if not (_finite(g.max_turn) and 0 <= g.max_turn <= 2 * math.pi):
            raise ConfigError("generator.max_turn", f"must be in [0, 2 pi] rad, got {g.max_turn}")
        if not g.robots or not all(isinstance(n, int) and 1 <= n <= 8 for n in g.robots):
            raise ConfigError(
                "generator.robots", f"must list robot counts in [1, 8], got {g.robots}"
            )
        from drake_push.model.shape_factory import SHAPES

        if not g.shapes or not all(kind in SHAPES for kind in g.shapes):
            raise ConfigError(
                "generator.shapes", f"must list some of {', '.join(SHAPES)}, got {g.shapes}"
            )
    for i, p in enumerate(c.perturbations):
        where = f"perturbations[{i}]"
        if p.field not in PERTURBABLE:
            raise ConfigError(
                f"{where}.field", f"must be one of {', '.join(PERTURBABLE)}, got '{p.field}'"
            )
        if p.distribution not in DISTRIBUTIONS:
            raise ConfigError(
                f"{where}.distribution",
                f"must be one of {', '.join(DISTRIBUTIONS)}, got '{p.distribution}'",
            )
        if p.mode not in MODES:
            raise ConfigError(f"{where}.mode", f"must be one of {', '.join(MODES)}, got '{p.mode}'")
        if p.mode == "relative" and PERTURBABLE[p.field] is None:
            raise ConfigError(
                f"{where}.mode", f"{p.field} has no nominal value to scale: use absolute"
            )
        if (p.distribution == "disc") != (p.field == "truth.com_offset"):
            raise ConfigError(
                f"{where}.distribution", "disc is for truth.com_offset, and it takes only disc"
            )
        for name in ("low", "high", "mean", "std"):
            if not _finite(getattr(p, name)):
                raise ConfigError(
                    f"{where}.{name}", f"must be a finite number, got {getattr(p, name)}"
                )
        if p.distribution == "uniform" and p.low > p.high:
            raise ConfigError(f"{where}.low", f"must be <= high = {p.high}, got {p.low}")
        if p.distribution == "normal" and p.std < 0:
            raise ConfigError(f"{where}.std", f"must be >= 0, got {p.std}")
        if p.distribution == "disc" and p.high < 0:
            raise ConfigError(f"{where}.high", f"must be a radius >= 0 m, got {p.high}")
    s = c.success
    for name in ("max_rms_position_error", "max_position_error", "trackable_plan_rms"):
        if not (_finite(getattr(s, name)) and getattr(s, name) > 0):
            raise ConfigError(f"success.{name}", f"must be > 0 m, got {getattr(s, name)}")
    if not (_finite(s.min_contact_fraction) and 0 <= s.min_contact_fraction <= 1):
        raise ConfigError(
            "success.min_contact_fraction", f"must be in [0, 1], got {s.min_contact_fraction}"
        )
