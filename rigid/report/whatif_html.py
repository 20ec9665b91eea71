"""A one-page HTML for ``rigid whatif``: modes before/after and, with ``--vary``, a figure of
the natural frequencies against the varied parameter (self-contained, figure embedded)."""

from __future__ import annotations

import base64
import html
from pathlib import Path

from rigid._atomic import write_text_atomic

__all__ = ["render_whatif_html"]


def render_whatif_html(res, rows, varied: str | None, *, path: Path) -> Path:  # noqa: ANN001
    """Write the what-if page; ``rows`` = [(value, [f_mech1, f_mech2, f_int1, f_int2], window), ...]."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from rigid.report.html import CSP_META

    parts = ["<!doctype html><html><head><meta charset='utf-8'>", CSP_META, "<title>rigid what-if</title>",
             "<style>body{font:15px/1.4 sans-serif;max-width:1100px;margin:2em auto}"
             "td,th{padding:3px 10px;border-bottom:1px solid #ddd}</style></head><body>",
             f"<h1>What if: {html.escape(', '.join(f'{k} = {v:g}' for k, v in res.changes.items()) or 'no change')}</h1>",
             f"<p>Operating window {res.window_before} &rarr; <b>{res.window_after}</b> Hz: "
             f"{html.escape(res.reason_after)}.</p><table><tr><th>mode</th><th>before [Hz]</th><th>after [Hz]</th></tr>"]
    for kind in ("mechanical", "integrated"):
        for i, (b, a) in enumerate(zip(getattr(res.before, kind), getattr(res.after, kind)), 1):
            parts.append(f"<tr><td>{kind} {i} ({a.dof})</td><td>{b.freq_hz:.3f}</td><td>{a.freq_hz:.3f}</td></tr>")
    parts.append("</table>")
    if rows:
        fig = Figure(figsize=(10, 5), dpi=100)
        FigureCanvasAgg(fig)
        ax = fig.add_subplot(1, 1, 1)
        xs = [r[0] for r in rows]
        names = ["1st mechanical", "2nd mechanical", "1st integrated", "2nd integrated"]
        for j, name in enumerate(names):
            ys = [r[1][j] if j < len(r[1]) else float("nan") for r in rows]
            ax.plot(xs, ys, marker="o", label=name)
        ax.set_yscale("log")
        ax.set_xlabel(f"{varied} [SI]", fontsize=12)
        ax.set_ylabel("natural frequency [Hz]", fontsize=12)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=11)
        import io

        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        b64 = base64.b64encode(buf.getvalue()).decode("ascii")
        parts.append(f"<img id='fig-vary' alt='natural frequencies against {html.escape(varied or '')}' "
                     f"src='data:image/png;base64,{b64}' style='width:100%'>")
    parts.append("</body></html>")
    write_text_atomic(Path(path), "\n".join(parts))
    return Path(path)
