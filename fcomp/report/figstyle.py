"""Figure styles (``--style``): how a finished figure is sized and saved.

``screen`` (the default) keeps a figure as it is built, about 7.5 in wide at 110 dpi.
``paper`` makes it a one-column figure of a two-column journal page: COLUMN_WIDTH wide at
PAPER_DPI, its text between PAPER_FONT_MIN and about 8 pt (a caption's size) and its lines
and markers thinned to the width. A style is applied to a built figure, so that every
figure (the paper's Figures 6-9, a run's, a sweep's, a tuning's, fcomp show's) gets it the
same way and no builder knows of styles.
"""

from __future__ import annotations

from typing import Any

from fcomp.errors import ParameterError
from fcomp.model.registry import FIGURE_STYLES as STYLES
#: The screen style's resolution.
SCREEN_DPI = 110
#: A column of a two-column journal page (IEEE: 3.5 in, Elsevier: 90 mm = 3.54 in).
COLUMN_WIDTH = 3.5
#: Print resolution of line art and plots that journals ask for at least.
PAPER_DPI = 300
#: The smallest text of a paper figure, in points (journals ask for 6-7 pt at print size).
PAPER_FONT_MIN = 6.0
#: The least height of a row of panels in a paper figure, in inches, and the height a row
#: of its legend adds (6 pt text and its spacing).
PANEL_HEIGHT = 1.25
LEGEND_ROW = 0.14
#: The tallest a paper figure gets, in inches (a page's column: 9-9.5 in).
PAPER_HEIGHT_MAX = 9.0


def check_style(style: str) -> None:
    if style not in STYLES:
        raise ParameterError(f"--style: unknown style '{style}'; allowed: {', '.join(STYLES)}")


def dpi(style: str) -> int:
    return PAPER_DPI if style == "paper" else SCREEN_DPI


def paper_font(size: float) -> float:
    """A screen figure's font size in points as the paper style sets it: 10 -> 7.5 (a
    title), 8 -> 6.5 (axis labels), 7 or less -> PAPER_FONT_MIN."""
    return max(PAPER_FONT_MIN, round(2.5 + 0.5 * size, 1))


def _one_legend(fig, long_label: int = 34) -> int:
    """The legends of the axes and of the figure as one legend under the axes, each label
    once (the panels of a figure name the same lines), in two columns (one when a label is
    long): a legend inside a column-width panel covers its data. Returns its rows."""
    legends = [*fig.legends, *(ax.get_legend() for ax in fig.axes)]
    entries: dict[str, object] = {}
    for legend in legends:
        if legend is None:
            continue
        for handle, text in zip(legend.legend_handles, legend.get_texts()):
            entries.setdefault(text.get_text(), handle)
        legend.remove()
    if not entries:
        return 0
    ncols = min(1 if max(map(len, entries)) > long_label else 2, len(entries))
    fig.legend(list(entries.values()), list(entries), loc="outside lower center",
               ncols=ncols, fontsize=PAPER_FONT_MIN, handlelength=1.8, handletextpad=0.5,
               columnspacing=1.0, borderaxespad=0.3, frameon=False)
    return -(-len(entries) // ncols)


def apply(fig, style: str) -> Any:
    """``fig`` in ``style`` (changed in place and returned): for ``paper``, COLUMN_WIDTH
    wide and as tall as its panels and its legend need (its height scaled by the square
    root of the width's ratio, at least PANEL_HEIGHT a row of panels, plus LEGEND_ROW a
    row of the legend; at most PAPER_HEIGHT_MAX), fonts by :func:`paper_font`, line widths and
    marker sizes by the width's ratio to the power 0.6, long titles wrapped to the width,
    and the legends as one under the axes (:func:`_one_legend`)."""
    check_style(style)
    if style != "paper":
        return fig
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from matplotlib.text import Text

    width, height = fig.get_size_inches()
    scale = COLUMN_WIDTH / width
    rows = max((ax.get_subplotspec().get_gridspec().nrows for ax in fig.axes
                if ax.get_subplotspec() is not None), default=1)
    legend_rows = _one_legend(fig)
    fig.set_size_inches(COLUMN_WIDTH, min(PAPER_HEIGHT_MAX, max(
        height * scale ** 0.5, rows * PANEL_HEIGHT) + legend_rows * LEGEND_ROW))
    thin = scale ** 0.6
    for line in fig.findobj(Line2D):
        line.set_linewidth(line.get_linewidth() * thin)
        line.set_markersize(line.get_markersize() * thin)
        line.set_markeredgewidth(line.get_markeredgewidth() * thin)
    for patch in fig.findobj(Patch):
        if patch.get_linewidth():
            patch.set_linewidth(patch.get_linewidth() * thin)
    in_legends = {t for legend in fig.legends for t in (*legend.get_texts(),
                                                          legend.get_title())}
    for text in set(fig.findobj(Text)):
        if text.get_fontsize() > PAPER_FONT_MIN:
            text.set_fontsize(paper_font(text.get_fontsize()))
        if len(text.get_text()) > 30 and text not in in_legends:  # (a legend lays out its
            text.set_wrap(True)  # texts itself) each line wrapped to the figure's width
    for ax in fig.axes:  # after the texts: ticks drawn later take this size too
        ax.tick_params(labelsize=PAPER_FONT_MIN, width=0.6, length=2.5, pad=2)
        for label in (ax.xaxis.label, ax.yaxis.label):  # one size, given or default
            label.set_fontsize(PAPER_FONT_MIN + 0.5)
        for spine in ax.spines.values():
            spine.set_linewidth(0.6)
    return fig


__all__ = ["STYLES", "apply", "check_style", "dpi", "paper_font", "COLUMN_WIDTH", "PAPER_DPI"]
