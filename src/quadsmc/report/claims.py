"""The claims table (Markdown) of :mod:`quadsmc.studies.claims`' results: the
body shared by claims.md and the README's claims section."""

from __future__ import annotations

NA = "not measurable"


def claims_markdown(claims, modes=("ideal", "physical")) -> str:
    head = "| id | thesis claim (section) | " + " | ".join(
        f"{m}: measured | {m}: verdict" for m in modes) + " | figure |"
    sep = "|" + "---|" * (3 + 2 * len(modes))
    lines = [head, sep]
    for c in claims:
        cells = []
        for m in modes:
            e = c["modes"].get(m, {})
            cells += [str(e.get("value", "")).replace("|", "\\|"), f"**{e.get('verdict', NA)}**"]
        fig = f"[Fig {c['figure']}]({c['figure_file']})" if c.get("figure_file") else f"Fig {c['figure']}"
        lines.append(f"| {c['id']} | {c['claim']} ({c['section']}) | " + " | ".join(cells) +
                     f" | {fig} |")
    return "\n".join(lines) + "\n"


def claims_section(claims, modes, notes: dict, tuning: dict | None) -> str:
    """The mode notes, the claims table and the GA finding: the body shared by
    claims.md and the README's claims section."""
    return ("".join(f"- **{m}**: {notes.get(m, '')}\n" for m in modes) + "\n"
            + claims_markdown(claims, modes) + tuning_markdown(tuning))


def tuning_markdown(tuning: dict | None) -> str:
    """The GA finding on C2 (issue 6), as a line under the claims table."""
    if not tuning:
        return ""
    t = tuning["tune"]
    return (f"\nWith GA-tuned gains ({t['params']}, pop {t['pop']} x {t['gens']} generations, "
            f"seed {t['seed']}; cost {t['start_cost']:.3g} -> {t['best_cost']:.3g}; "
            f"`{tuning['gains_file']}`), claim {tuning['claim']} in {tuning['mode']} mode: "
            f"{tuning['value']}: **{tuning['verdict']}**.\n")
