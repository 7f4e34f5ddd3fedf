"""Where the text of a drawn figure lies, to test that no two texts overlap.

After ``fig.canvas.draw()`` (which also runs the constrained layout) every text matplotlib
actually rendered has a window extent in pixels. The texts are named from the figure's own
structure (each axes' tick labels, offset texts, axis labels, titles and annotations, each
legend's texts, the suptitle and the figure's texts), and each legend's box counts as a box a
text of anything else must not enter. A text that was drawn but that this list does not name
fails the check: a new kind of text cannot go unchecked."""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass
from itertools import combinations
from unittest import mock

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.text import Text
from matplotlib.transforms import Bbox

# px: boxes are floats and span each font's full ascent and descent, so texts matplotlib stacks
# or abuts (legend rows, a tick label beside an axis label) can share a boundary to within
# rounding with no glyph touching; an overlap is one deeper than a pixel in both x and y.
TOLERANCE = 1.0


@dataclass(frozen=True)
class Item:
    """A drawn text or a legend's box: its name for a message, its box, and the legend it belongs
    to (None: no legend), so that a legend's texts are not said to overlap its own box."""

    name: str
    box: Bbox
    legend: int | None
    is_text: bool


def _axes_name(k: int, a) -> str:
    return f"axes {k} ({a.get_ylabel() or a.get_title() or 'unlabelled'})"


def _named_texts(fig) -> dict[int, tuple[str, int | None]]:
    """id(text) -> (its name, the id of its legend or None), for every text the figure owns."""
    named: dict[int, tuple[str, int | None]] = {}
    for k, a in enumerate(fig.axes):
        where = _axes_name(k, a)
        for axis, xy in ((a.xaxis, "x"), (a.yaxis, "y")):
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                for label in (tick.label1, tick.label2):
                    named[id(label)] = (f"{where} {xy} tick label", None)
            named[id(axis.label)] = (f"{where} {xy} label", None)
            named[id(axis.get_offset_text())] = (f"{where} {xy} offset text", None)
        for title in (a.title, a._left_title, a._right_title):
            named[id(title)] = (f"{where} title", None)
        for text in a.texts:
            named[id(text)] = (f"{where} text", None)
        legend = a.get_legend()
        if legend is not None:
            for text in legend.get_texts():
                named[id(text)] = (f"{where} legend text", id(legend))
            named[id(legend.get_title())] = (f"{where} legend title", id(legend))
    for text in fig.texts + [t for t in (fig._suptitle, fig._supxlabel, fig._supylabel) if t is not None]:
        named[id(text)] = ("figure text", None)
    return named


@contextmanager
def _recording(drawn: dict[int, tuple[Text, Bbox]]):
    """Record each non-empty visible text as it is drawn, with its extent for that renderer
    (an annotation whose point lies outside its axes is not drawn, so it is not recorded)."""
    draw = Text.draw

    def recorded(self, renderer):
        draw(self, renderer)
        if self.get_visible() and self.get_text().strip():
            drawn[id(self)] = (self, self.get_window_extent(renderer).frozen())

    with mock.patch.object(Text, "draw", recorded):
        yield


def drawn_items(fig) -> list[Item]:
    """Draw ``fig`` on an Agg canvas (a closed pyplot figure keeps a canvas that draws nothing)
    and return its drawn texts and its legends' boxes."""
    FigureCanvasAgg(fig)
    drawn: dict[int, tuple[Text, Bbox]] = {}
    with _recording(drawn):
        fig.canvas.draw()
    named = _named_texts(fig)
    unnamed = [text.get_text() for key, (text, _) in drawn.items() if key not in named]
    assert not unnamed, f"texts drawn that the check does not name: {unnamed}"
    items = [Item(f"{named[key][0]} {text.get_text()!r}", box, named[key][1], True)
             for key, (text, box) in drawn.items()]
    renderer = fig.canvas.get_renderer()
    for k, a in enumerate(fig.axes):
        legend = a.get_legend()
        if legend is not None and legend.get_visible():
            items.append(Item(f"{_axes_name(k, a)} legend box", legend.get_window_extent(renderer).frozen(),
                              id(legend), False))
    return items


def _depth(a: Bbox, b: Bbox) -> float:
    """How deep two boxes overlap [px]: the smaller of the overlaps in x and in y (<= 0: apart)."""
    return min(min(a.x1, b.x1) - max(a.x0, b.x0), min(a.y1, b.y1) - max(a.y0, b.y0))


def overlaps(items: list[Item]) -> list[str]:
    """Each pair of items whose boxes overlap by more than TOLERANCE, but not a legend's text
    with that legend's own box (the box holds it)."""
    found = []
    for p, q in combinations(items, 2):
        if p.legend is not None and p.legend == q.legend and not (p.is_text and q.is_text):
            continue
        depth = _depth(p.box, q.box)
        if depth > TOLERANCE:
            found.append(f"{p.name} and {q.name} overlap by {depth:.1f} px")
    return found


def outside(fig, items: list[Item]) -> list[str]:
    """The texts that leave the figure by more than TOLERANCE: cut off in the saved image."""
    frame = fig.bbox
    return [f"{it.name} leaves the figure" for it in items if it.is_text and (
        it.box.x0 < frame.x0 - TOLERANCE or it.box.y0 < frame.y0 - TOLERANCE
        or it.box.x1 > frame.x1 + TOLERANCE or it.box.y1 > frame.y1 + TOLERANCE)]
