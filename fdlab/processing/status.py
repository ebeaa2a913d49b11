"""The status codes of a processed record: one table, used by records.csv and the report.

A record's ``status`` (records.csv, results.h5) is ``ok`` or ``rejected: CODE``, where
``CODE`` is a key of :data:`STATUS_CODES`, possibly qualified by the channel or quantity
concerned (``no_signal:force``, ``nonfinite:e_d``), possibly followed by ``": "`` and a
detail (``rejected: too short: 9 whole periods < 25 per block``). The code is fixed text
that a script can count on; the details with numbers also go to the drop log
(threshold.json, threshold.md). :func:`status_code` recovers the code of a status.

The drop log (cf. MNE's ``Epochs.drop_log``) lists every rejected record and every block
dropped from a kept record as a :class:`Drop`: the file, a fixed code
(:data:`STATUS_CODES` for a record, :data:`BLOCK_CODES` for a block), the qualifier and
a free detail string with the numbers.

Only an ``ok`` record takes part in a sweep's threshold and maximum, and an ``ok`` record
has finite F0, E_d and e_d (:data:`FINITE_WHEN_OK`).
"""

from __future__ import annotations

from dataclasses import dataclass

#: status of a record that was processed and passed every check
OK = "ok"
#: prefix of every other status
REJECTED = "rejected: "

#: code -> what it means (the report prints this table for the codes present)
STATUS_CODES: dict[str, str] = {
    OK: "processed: every check passed",
    "overload/clipping": "an overload flag or clipped samples on the force, acceleration or "
                         "velocity channel (`process --keep-flagged` uses such records)",
    "nonfinite_samples": "NaN or Inf samples in the channel named after the colon (ingest "
                         "refuses these; the run file was written or edited elsewhere)",
    "undersampled": "fewer than 8 samples per excitation period (sample rate / excitation_hz): "
                    "the period integrals (Eq. 19), the force extremes (Eq. 20) and the "
                    "stick detection need more; check excitation_hz and the sample rate",
    "too short": "fewer whole excitation periods than one block holds",
    "no steady block": "the force amplitude changes within every block (a transient)",
    "no_signal": "the channel named after the colon carries no signal at the excitation "
                 "frequency (dead, disconnected or constant); check the sensor and its cable",
    "negative_input_power": "mean input power negative: E_d (Eq. 19) below zero by more than "
                            "three standard errors; the force or the velocity polarity is "
                            "inverted (check the sign of its EU value)",
    "nonfinite": "the result named after the colon is NaN or Inf (e.g. an EU value so large "
                 "that F0 overflows)",
    "no_steady_cycles": "loop mode: fewer than 3 steady cycles (the others are ramp-up, "
                        "ramp-down, unsteady or unsettled cycles, listed in cycles.csv); "
                        "record more steady cycles",
}

#: code -> what it means, for a block dropped from a record that is kept (its other blocks
#: give the record's quantities); only in the drop log, never a record's status
BLOCK_CODES: dict[str, str] = {
    "transient": "the force amplitude changes within the block by more than steady_tol "
                 "(between the means of its first and second half periods)",
}

#: loop mode (``process --mode loop``): why a cycle is left out of its record's results
#: (column ``reason`` of cycles.csv)
LOOP_CYCLE_REASONS: dict[str, str] = {
    "ramp_up": "before the record's steady cycles, at a smaller amplitude (the drive was "
               "still ramping up)",
    "ramp_down": "after the record's steady cycles, at a smaller amplitude (the drive was "
                 "ramping down)",
    "unsteady": "between steady cycles, at a smaller amplitude (the drive or the contact "
                "changed within the record)",
    "unsettled": "at the steady amplitude, but the loop does not close (the force ends more "
                 "than 2 % of its amplitude away from its start): the first cycle after the "
                 "amplitude changed, the contact not yet in its steady loop",
}

#: loop mode: what flags a record that stays ``ok`` (column ``flag`` of loops.csv)
LOOP_FLAGS: dict[str, str] = {
    "scatter": "scatter: the steady cycles' E_d spread {spread:.1%} > {bound:.0%}",
}


def loop_cycle_reason(code: str, detail: str = "") -> str:
    """A cycle's reason ``CODE[: detail]``; ``code`` must be in :data:`LOOP_CYCLE_REASONS`."""
    if code not in LOOP_CYCLE_REASONS:
        raise KeyError(f"unknown cycle reason {code!r}")
    return code + (f": {detail}" if detail else "")

#: why a processed record's regime is ``undecided`` (column ``regime_reason``): code ->
#: meaning. The record stays ``ok`` (its E_d and F0 are sound) but takes no side in its
#: sweep's threshold.
UNDECIDED_REASONS: dict[str, str] = {
    "few_passages": "too few velocity zero passages could be timed (a window of the fit ran "
                    "off the block, or the velocity hardly crosses zero)",
    "noisy_timing": "the stick fraction's 2-sigma interval holds both 0 and 0.5 %: the "
                    "noise does not tell a short stick from none (more periods per block, "
                    "a higher sample rate or less noise would)",
}


def undecided(code: str, detail: str = "") -> str:
    """The ``regime_reason`` ``undecided: CODE[: detail]``; ``code`` must be in the table."""
    if code not in UNDECIDED_REASONS:
        raise KeyError(f"unknown undecided reason {code!r}")
    return f"undecided: {code}" + (f": {detail}" if detail else "")


#: the quantities an ``ok`` record must have finite
FINITE_WHEN_OK = ("F0_N", "F0_std_N", "Ed_J", "Ed_std_J", "e_d")


def rejected(code: str, qualifier: str = "", detail: str = "") -> str:
    """The status ``rejected: CODE[:qualifier][: detail]``; ``code`` must be in the table."""
    if code not in STATUS_CODES or code == OK:
        raise KeyError(f"unknown status code {code!r}")
    text = REJECTED + code + (f":{qualifier}" if qualifier else "")
    return text + (f": {detail}" if detail else "")


@dataclass(frozen=True)
class Drop:
    """One entry of the drop log: a rejected record, or a block dropped from a record.

    Attributes
    ----------
    file : str
        The record's file.
    code : str
        Fixed text: a key of :data:`STATUS_CODES` (a record) or of :data:`BLOCK_CODES`
        (a block).
    detail : str
        Free text with the numbers (``9 whole periods < 25 per block``), or ``""``.
    qualifier : str
        The channel or quantity concerned (``force`` of ``no_signal:force``), or ``""``.
    block : int or None
        The block's index; None for the whole record.
    """

    file: str
    code: str
    detail: str = ""
    qualifier: str = ""
    block: int | None = None

    def __post_init__(self) -> None:
        codes = STATUS_CODES if self.block is None else BLOCK_CODES
        if self.code not in codes or self.code == OK:
            raise KeyError(f"unknown {'status' if self.block is None else 'block'} code "
                           f"{self.code!r}")

    @property
    def status(self) -> str:
        """The record's status without the detail: ``rejected: CODE[:qualifier]``."""
        return rejected(self.code, self.qualifier)

    @property
    def reason(self) -> str:
        """The drop-log line: ``rejected: CODE[:qualifier][: detail]`` for a record,
        ``block N: CODE[: detail]`` for a block."""
        if self.block is None:
            return rejected(self.code, self.qualifier, self.detail)
        return f"block {self.block}: {self.code}" + (f": {self.detail}" if self.detail else "")

    def to_dict(self) -> dict:
        """The entry of ``drop_log`` in threshold.json: file, reason, code, qualifier,
        detail, block (null for a record)."""
        return {"file": self.file, "reason": self.reason, "code": self.code,
                "qualifier": self.qualifier, "detail": self.detail, "block": self.block}


def status_code(status: str) -> str:
    """The code of a status (``ok``, ``no_signal``, ``too short``, ...); ``""`` when the
    status is not one of :data:`STATUS_CODES` (e.g. a table written by an older fdlab)."""
    if status == OK:
        return OK
    if not isinstance(status, str) or not status.startswith(REJECTED):
        return ""
    rest = status[len(REJECTED):]
    matches = [c for c in STATUS_CODES if c != OK and rest.startswith(c)
               and rest[len(c):len(c) + 1] in ("", ":", " ")]
    return max(matches, key=len) if matches else ""


def status_counts(statuses) -> dict[str, int]:
    """How many records have each code, in the table's order (codes with no record left
    out; unknown statuses counted under ``""``)."""
    counts: dict[str, int] = {}
    for s in statuses:
        code = status_code(s)
        counts[code] = counts.get(code, 0) + 1
    order = list(STATUS_CODES) + [""]
    return {c: counts[c] for c in order if c in counts}


__all__ = ["BLOCK_CODES", "FINITE_WHEN_OK", "LOOP_CYCLE_REASONS", "LOOP_FLAGS", "OK", "REJECTED",
           "STATUS_CODES", "UNDECIDED_REASONS", "Drop", "loop_cycle_reason", "rejected",
           "status_code", "status_counts", "undecided"]
