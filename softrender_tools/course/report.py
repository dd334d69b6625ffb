"""The class's report for one task: a self-contained HTML page beside its PNG thumbnails."""

from __future__ import annotations

from html import escape


def html_report(task: int, title: str, grades, pairs, seconds: float, memory_mb: int, threshold: float) -> str:
    """One row per student (``tr.student``, ``data-student``, ``data-verdict``), thumbnails per scene, pairs."""
    rows = []
    for g in grades:
        pics = []
        for scene, ok, summary, names in g.scenes:
            imgs = "".join(f'<figure><img class="{k}" src="{escape(names[k])}" alt="{k} {escape(scene)}" '
                           f'width="120"><figcaption>{k}</figcaption></figure>'
                           for k in ("student", "reference", "difference") if k in names)
            pics.append(f'<div class="scene {"ok" if ok else "bad"}" data-scene="{escape(scene)}">'
                        f'<b>{escape(scene)}</b> {"ok" if ok else "not ok"}<div class="pics">{imgs}</div>'
                        f'<small>{escape(summary)}</small></div>')
        messages = "".join(f"<li>{escape(m)}</li>" for m in g.messages[:30])
        touched = (f'<p class="touched">edited files it was not to: {escape(", ".join(g.touched))}</p>'
                   if g.touched else "")
        rows.append(
            f'<tr class="student" id="s-{escape(g.student)}" data-student="{escape(g.student)}" '
            f'data-verdict="{g.verdict}">'
            f"<td>{escape(g.student)}<br><small>{escape(g.name)}</small></td><td><code>{escape(g.variants)}</code></td>"
            f'<td class="verdict {g.verdict}">{g.verdict}</td>'
            f"<td>{g.tests_passed} passed, {g.tests_failed} failed</td><td>{g.images_ok}/{g.images}</td>"
            f"<td>{g.seconds:.1f} s</td>"
            f'<td>{"".join(pics)}{touched}'
            f'{f"<details open><summary>messages</summary><ul class=messages>{messages}</ul></details>" if messages else ""}'
            f"</td></tr>")
    similar = ("".join(f'<tr class="pair"><td>{escape(a)}</td><td>{escape(b)}</td><td>{escape(grp)}</td>'
                       f"<td>{s:.2f}</td></tr>" for s, a, b, grp in pairs)
               or '<tr><td colspan="4">none</td></tr>')
    counts = {v: sum(g.verdict == v for g in grades) for v in ("pass", "fail", "timeout", "error")}
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>Task {task}: {escape(title)}, grades</title>
<style>
body {{ font-family: sans-serif; margin: 1.5em; }}
table {{ border-collapse: collapse; }} td, th {{ border: 1px solid #ccc; padding: 4px 6px; vertical-align: top; }}
.verdict.pass {{ background: #cfc; }} .verdict.fail {{ background: #fcc; }}
.verdict.timeout {{ background: #fdb; }} .verdict.error {{ background: #ddd; }}
.scene {{ display: inline-block; margin: 0 6px 6px 0; }} .scene.bad b {{ color: #b00; }}
.pics {{ display: flex; }} figure {{ margin: 2px; }} figcaption {{ font-size: 70%; text-align: center; }}
img {{ image-rendering: pixelated; border: 1px solid #999; }} .touched {{ color: #b00; }}
</style></head><body>
<h1>Task {task}: {escape(title)}</h1>
<p id="summary">{len(grades)} submissions: {", ".join(f"{n} {v}" for v, n in counts.items())}.
Limits per submission: {seconds:g} s, {memory_mb} MB. Images: the student's, OpenGL's (the reference) and their
difference, per scene.</p>
<table id="grades"><thead><tr><th>student</th><th>algorithms</th><th>verdict</th><th>tests</th><th>images</th>
<th>time</th><th>scenes and messages</th></tr></thead><tbody>
{"".join(rows)}
</tbody></table>
<h2>Similar submissions</h2>
<p>Token fingerprints (winnowing) of the files each student edited, what the handout gave subtracted, compared
between students of the same algorithms; pairs at or above {threshold:g} of shared fingerprints.</p>
<table id="similar"><thead><tr><th>student</th><th>student</th><th>algorithms</th><th>shared</th></tr></thead>
<tbody>{similar}</tbody></table>
</body></html>
"""
