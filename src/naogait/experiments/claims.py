"""The thesis' claims that the report checks, as one table of data.

Each :class:`Claim` is one result of the thesis' chapter 6 (J. J. Alcaraz-Jiménez, 2014) as
the report compares it with the simulation: where the thesis states it, the quantity, the
thesis' value and unit, and the rule that decides the verdict with its tolerance. The
experiment sections measure the simulation's side of each claim of their section
(:class:`~naogait.experiments.results.Measured`); the verdicts, the thesis' values in the
report's tables and the texts of the comparisons all come from :data:`CLAIMS`.

Rules (the verdict functions of :mod:`naogait.experiments.results`):

- :data:`VALUE`: a number, agrees if ``|sim - thesis| <= tolerance``
  (:func:`~naogait.experiments.results.compare_value`);
- :data:`RATE`: a survival count ``(survived, trials)``, agrees if the thesis' rate lies in
  the simulation's 95 % Wilson interval (:func:`~naogait.experiments.results.compare_rate`);
- :data:`EFFECT`: the sign of a difference between two configurations, agrees if the one the
  thesis found better is better (:func:`~naogait.experiments.results.compare_effect`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

from naogait.errors import InvalidInput
from naogait.experiments.spec import CONTROLLER_NAMES

__all__ = ["CLAIMS", "EFFECT", "RATE", "RULES", "UNITS", "VALUE", "Claim", "claims_of",
           "effect_text", "thesis_cell"]  # fmt: skip

VALUE = "value"
RATE = "rate"
EFFECT = "effect"
#: The comparison rules.
RULES: tuple[str, ...] = (VALUE, RATE, EFFECT)
#: Units a claim may be stated in ("" for counts and rates).
UNITS: tuple[str, ...] = ("m/s", "rad/s", "deg/s", "deg", "s", "%", "N s", "cycles", "")


@dataclass(frozen=True)
class Claim:
    """One claim of the thesis and how the report checks it.

    Attributes:
        id: Unique key, ``"<section>/<quantity>[/<configuration>]"``.
        section: Report section that checks it (``"6.2"``, ..., ``"speeds"``).
        quantity: What is compared, as the report names it.
        rule: :data:`VALUE`, :data:`RATE` or :data:`EFFECT`.
        unit: Unit of the values (one of :data:`UNITS`).
        source: Where the thesis states it (section, figure and the words).
        value: The thesis' value: a number in ``unit`` (:data:`VALUE`), ``(survived,
            trials)`` (:data:`RATE`), None for an effect.
        tolerance: :data:`VALUE`: allowed absolute difference in ``unit``; None when the run
            sets it (one step of the plan's grid); a run may widen it to its resolution.
        digits: Decimals of the numbers in the report.
        text: How the report states the thesis' side, if not the formatted value; for an
            effect a template whose ``{better}`` and ``{worse}`` are the values of the claims
            named in ``between``.
        between: :data:`EFFECT`: ids of the claims for the better and the worse
            configuration whose values the effect restates, or None.
        higher_is_better: :data:`EFFECT`: whether the better configuration has the higher
            value.
    """

    id: str
    section: str
    quantity: str
    rule: str
    unit: str
    source: str
    value: float | tuple[int, int] | None = None
    tolerance: float | None = None
    digits: int = 2
    text: str | None = None
    between: tuple[str, str] | None = None
    higher_is_better: bool | None = None

    def __post_init__(self) -> None:
        if self.rule not in RULES:
            raise InvalidInput(f"claim {self.id}: rule must be one of {RULES}, got {self.rule!r}")
        if self.unit not in UNITS:
            raise InvalidInput(f"claim {self.id}: unit must be one of {UNITS}, got {self.unit!r}")
        if not self.source or not self.quantity:
            raise InvalidInput(f"claim {self.id}: source and quantity must not be empty")
        if self.rule == VALUE and not (isinstance(self.value, float) and (
                self.tolerance is None or self.tolerance > 0.0)):  # fmt: skip
            raise InvalidInput(f"claim {self.id}: a value claim needs a float value and a "
                               f"positive tolerance or None, got {self.value!r}, "
                               f"{self.tolerance!r}")  # fmt: skip
        if self.rule == RATE and not (
                isinstance(self.value, tuple) and len(self.value) == 2
                and all(isinstance(v, int) for v in self.value)
                and 0 <= self.value[0] <= self.value[1] and self.value[1] > 0):  # fmt: skip
            raise InvalidInput(f"claim {self.id}: a rate claim needs (survived, trials) with "
                               f"0 <= survived <= trials, trials > 0, got {self.value!r}")
        if self.rule == EFFECT and not (self.value is None and self.text
                                        and isinstance(self.higher_is_better, bool)):
            raise InvalidInput(f"claim {self.id}: an effect claim needs a text and "
                               f"higher_is_better, and no value")  # fmt: skip


def _fastest(claim: Claim, axis: str, configuration: str, tolerance: float) -> Claim:
    """The fastest-speed search's claim on a largest stable speed of thesis 6.2."""
    return replace(claim, id=f"speeds/{axis}/{configuration}", section="speeds",
                   quantity=f"fastest {axis} speed, {CONTROLLER_NAMES[configuration]}",
                   tolerance=tolerance)  # fmt: skip


def _table(claims: Sequence[Claim]) -> dict[str, Claim]:
    table: dict[str, Claim] = {}
    for claim in claims:
        if claim.id in table:
            raise InvalidInput(f"claim ids must be unique, got {claim.id!r} twice")
        table[claim.id] = claim
    return table


#: The claims of the thesis' chapter 6 sections, in report order.
_CHAPTER_6: tuple[Claim, ...] = (
    Claim("6.2/forward/am", "6.2", "largest stable forward speed, AM", VALUE, "m/s",
          "6.2, Fig. 6.1a: with the controller 'the robot is able to reach a velocity of "
          "0.2 m/s'", 0.20),
    Claim("6.2/forward/open_loop", "6.2", "largest stable forward speed, open loop", VALUE,
          "m/s", "6.2, Fig. 6.1a: without it 'the robot cannot go faster than 0.08 m/s'", 0.08),
    Claim("6.2/forward/am_raises_speed", "6.2", "AM raises the largest stable forward speed",
          EFFECT, "m/s", "6.2, Fig. 6.1a", text="{better:.2f} vs {worse:.2f} m/s",
          between=("6.2/forward/am", "6.2/forward/open_loop"), higher_is_better=True),
    Claim("6.2/forward/am_lowers_gyro", "6.2",
          "AM lowers the gyro std of forward walking (step sizes stable in both)", EFFECT,
          "deg/s", "6.2, Fig. 6.1a: 'the gait is more stable when the controller is enabled'",
          text="Fig. 6.1: lower with AM at every step size", higher_is_better=False),
    Claim("6.2/sideways/am", "6.2", "largest stable sideways speed, AM", VALUE, "m/s",
          "6.2, Fig. 6.1b: the controller 'allows a maximum speed of 0.1 m/s'", 0.10),
    Claim("6.2/sideways/open_loop", "6.2", "largest stable sideways speed, open loop", VALUE,
          "m/s", "6.2, Fig. 6.1b: without it 'the robot can barely move (0.02 m/s) stably'",
          0.02),
    Claim("6.2/sideways/am_raises_speed", "6.2", "AM raises the largest stable sideways speed",
          EFFECT, "m/s", "6.2, Fig. 6.1b", text="{better:.2f} vs {worse:.2f} m/s",
          between=("6.2/sideways/am", "6.2/sideways/open_loop"), higher_is_better=True),
    Claim("6.2/sideways/am_lowers_gyro", "6.2",
          "AM lowers the gyro std of sideways walking (step sizes stable in both)", EFFECT,
          "deg/s", "6.2, Fig. 6.1b: 'the angular momentum controller substantially improves "
          "stability'", text="Fig. 6.1: lower with AM at every step size",
          higher_is_better=False),
    Claim("6.2/sideways/timing_lowers_gyro", "6.2",
          "timing control slightly lowers the sideways gyro std at the top step size", EFFECT,
          "deg/s", "6.2, Fig. 6.1b: 'the timing controller ... only improves slightly the "
          "stability for the top step sizes'",
          text="Fig. 6.1b: a slight improvement at the largest step sizes only",
          higher_is_better=False),
    Claim("6.3.1/rebound/open_loop", "6.3.1", "rebound reduction, open loop", VALUE, "%",
          "6.3.1, Fig. 6.2: 'the magnitude of the peak angular velocity in the first rebound "
          "is reduced only by 18%'", 18.0, tolerance=15.0, digits=0),
    Claim("6.3.1/settling/open_loop", "6.3.1", "settling time, open loop", VALUE, "s",
          "6.3.1, Fig. 6.2: 'the robot oscillates from one side to the other during the next "
          "four seconds'", 4.0, tolerance=1.5, text="about 4 s"),
    Claim("6.3.1/rebound/am", "6.3.1", "rebound reduction, AM", VALUE, "%",
          "6.3.1, Fig. 6.2: 'Enabling the controller increases the reduction rate to 88%'",
          88.0, tolerance=15.0, digits=0),
    Claim("6.3.1/settling/am", "6.3.1", "settling time, AM", VALUE, "s",
          "6.3.1, Fig. 6.2: 'the equilibrium position is recovered in 1.25 seconds'", 1.25,
          tolerance=0.5),
    Claim("6.3.1/am_raises_rebound", "6.3.1", "AM raises the rebound reduction", EFFECT, "%",
          "6.3.1, Fig. 6.2", digits=0, text="{better:g} % vs {worse:g} %",
          between=("6.3.1/rebound/am", "6.3.1/rebound/open_loop"), higher_is_better=True),
    Claim("6.3.1/am_shortens_settling", "6.3.1", "AM shortens the settling time", EFFECT, "s",
          "6.3.1, Fig. 6.2", text="{better:g} s vs about {worse:g} s",
          between=("6.3.1/settling/am", "6.3.1/settling/open_loop"), higher_is_better=False),
    Claim("6.3.1/largest_tilt/am", "6.3.1", "largest recovered tilt, AM", VALUE, "deg",
          "6.3.1: 'the robot is tilted laterally by 45 degrees' (errata 6.3.1: not literal)",
          45.0, tolerance=5.0, digits=1),
    Claim("6.3.2.1/resync/am", "6.3.2.1", "resynchronisation time, timing off", VALUE, "s",
          "6.3.2.1, Fig. 6.4 (upper row): 'the balance is not fully recovered until 150 ms "
          "later'", 0.15, tolerance=0.1),
    Claim("6.3.2.1/resync/am_timing", "6.3.2.1", "resynchronisation time, timing on", VALUE,
          "s", "6.3.2.1, Fig. 6.4 (lower row): 'the robot recovers the regular pace after "
          "60 ms'", 0.06, tolerance=0.1),
    Claim("6.3.2.1/timing_shortens_resync", "6.3.2.1",
          "timing control shortens the resynchronisation", EFFECT, "s",
          "6.3.2.1, Fig. 6.4: 'after 60 ms' against '150 ms later'", text="60 ms vs 150 ms",
          higher_is_better=False),
    Claim("6.3.2.1/timing_survives_larger", "6.3.2.1",
          "timing control survives larger lateral pushes", EFFECT, "N s",
          "6.3.2.1, Fig. 6.4: 'even though the magnitude of the lateral disturbance is "
          "considerably higher'",
          text="Fig. 6.4: recovery although the push is considerably stronger",
          higher_is_better=True),
    Claim("6.3.2.2/survived/am", "6.3.2.2", "ball survived, AM", RATE, "",
          "6.3.2.2, Fig. 6.6: with the controller the robot 'manages to reject the "
          "disturbance in all cases'", (10, 10)),
    Claim("6.3.2.2/survived/open_loop", "6.3.2.2", "ball survived, open loop", RATE, "",
          "6.3.2.2, Fig. 6.6: 'the robot falls backwards in all 10 experiences without the "
          "controller'", (0, 10)),
    Claim("6.3.2.2/am_turns_falls", "6.3.2.2", "AM turns falls into recoveries", EFFECT, "",
          "6.3.2.2, Fig. 6.6", text="{better[0]}/{better[1]} vs {worse[0]}/{worse[1]}",
          between=("6.3.2.2/survived/am", "6.3.2.2/survived/open_loop"),
          higher_is_better=True),
    Claim("6.3.3/survived/am_timing", "6.3.3", "ball survived, AM + timing", RATE, "",
          "6.3.3, Fig. 6.7: one impact while walking forward at 0.12 m/s, recovered",
          (1, 1)),
    Claim("6.3.3/full_beats_open_loop", "6.3.3",
          "the full controller survives the ball more often than open loop", EFFECT, "",
          "6.3.3, Fig. 6.7", text="the thesis shows a recovery with both controllers",
          higher_is_better=True),
    Claim("6.3.3/timing_delays", "6.3.3",
          "the timing controller delays support exchanges after the impact", EFFECT, "cycles",
          "6.3.3, Fig. 6.7: 'the timing controller delays the beginning of the next step "
          "until the rotation in the frontal plane is reduced'", digits=1,
          text="Fig. 6.7: the next step waits until the frontal rotation is reduced",
          higher_is_better=True),
)  # fmt: skip
_LARGEST_STABLE = {c.id: c for c in _CHAPTER_6 if c.section == "6.2" and c.rule == VALUE}

#: Every claim the report checks, in report order (section by section). The fastest speeds
#: check the largest stable speeds of 6.2 with the thesis' own grid step as tolerance (10 mm
#: steps of 250 ms: 0.04 m/s forward, 0.02 m/s sideways), or the search's resolution.
CLAIMS: dict[str, Claim] = _table((
    *_CHAPTER_6,
    *(_fastest(_LARGEST_STABLE[f"6.2/{motion}/{c}"], motion, c, tolerance)
      for motion, tolerance in (("forward", 0.04), ("sideways", 0.02))
      for c in ("open_loop", "am")),
))


def claims_of(section: str) -> list[Claim]:
    """The claims a section checks, in report order."""
    return [c for c in CLAIMS.values() if c.section == section]


def effect_text(claim: Claim) -> str:
    """The thesis' side of an effect claim: its text, with the values it restates."""
    if claim.between is None:
        return claim.text or ""
    better, worse = (CLAIMS[i].value for i in claim.between)
    return (claim.text or "").format(better=better, worse=worse)


def thesis_cell(claim_id: str, spec: str = "g") -> str:
    """The thesis' value of a claim for a table cell (``format(value, spec)``); ``-`` if none.

    Args:
        claim_id: A key of :data:`CLAIMS`; a configuration without a claim gives ``-``.
        spec: Format specification of a number (``".2f"``); a rate is ``survived/trials``.
    """
    claim = CLAIMS.get(claim_id)
    if claim is None:
        return "-"
    if claim.rule == RATE:
        survived, trials = claim.value
        return f"{survived}/{trials}"
    if claim.rule == EFFECT:
        raise InvalidInput(f"claim {claim_id}: an effect has no value for a table cell")
    return format(claim.value, spec)

