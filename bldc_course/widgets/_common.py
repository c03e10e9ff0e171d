"""What the panels share: the figure shown as a PNG in the page, axis rescaling, legends."""

from __future__ import annotations

import io

import ipywidgets as widgets
import numpy as np

__all__ = ["DPI", "FigureImage", "rescale", "legends"]
#: Resolution (dots per inch) of the panels' figures in the page.
DPI = 80


class FigureImage:
    """A figure shown in an ``ipywidgets.Image`` and redrawn in place.

    :meth:`show` takes a new figure: drawn once with its own (constrained) layout, which
    is then kept. :meth:`refresh` redraws it after the data of some of its artists (the
    *dynamic* ones: a run's lines, a title, a legend) changed: while every axis keeps its
    limits, the rest (axes, ticks, labels, a front: most of the text, which is most of
    the drawing time) is a saved background, restored, and only the dynamic artists are
    drawn on it; when a limit moved, the whole figure is drawn again. Then a fast PNG
    encoding. ``output`` is an ``ipywidgets.Output`` that holds the image (so a panel's
    ``output`` still shows its figure).
    """

    def __init__(self):
        self.image = widgets.Image(format="png", layout=widgets.Layout(max_width="100%"))
        self.image.add_class("bldc-panel-figure")  # (for the browser tests)
        self.output = widgets.Output()
        self.output.outputs = (
            {
                "output_type": "display_data",
                "metadata": {},
                "data": {
                    "text/plain": "figure",
                    "application/vnd.jupyter.widget-view+json": {
                        "version_major": 2,
                        "version_minor": 0,
                        "model_id": self.image.model_id,
                    },
                },
            },
        )
        self.figure = None
        self._background = None
        self._limits = None

    def show(self, fig):
        """Lay out and draw a new figure, then show it."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        fig.set_dpi(DPI)
        fig.patch.set_facecolor("white")  # an RGBA PNG on any page background
        FigureCanvasAgg(fig)  # (sets fig.canvas)
        fig.canvas.draw()  # the layout engine places the axes once ...
        fig.set_layout_engine("none")  # ... and they stay there
        for ax in fig.axes:  # so does a legend placed "best": its search through the
            lg = ax.get_legend()  # data is slower than drawing the figure
            if lg is not None and getattr(lg, "_loc", None) == 0 and hasattr(lg, "set_loc"):
                lg.set_loc(tuple(lg.get_window_extent().transformed(ax.transAxes.inverted()).p0))
        self.figure, self._background = fig, None
        self._send()

    def _axis_limits(self):
        axes = list(self.figure.axes)
        axes += [c for ax in self.figure.axes for c in ax.child_axes]  # (secondary axes)
        return tuple((ax.get_xlim(), ax.get_ylim()) for ax in axes)

    def refresh(self, dynamic):
        """Redraw after the artists ``dynamic`` changed; send the PNG to the page.

        Parameters
        ----------
        dynamic : sequence of matplotlib.artist.Artist
            Every artist whose data, text or visibility changed since the last draw.
        """
        fig, canvas = self.figure, self.figure.canvas
        limits = self._axis_limits()
        if self._background is None or limits != self._limits:
            for a in dynamic:  # the background: the figure without them
                a.set_animated(True)
            try:
                canvas.draw()
            finally:
                for a in dynamic:  # (at rest the figure draws whole, e.g. in savefig)
                    a.set_animated(False)
            self._background, self._limits = canvas.copy_from_bbox(fig.bbox), limits
        else:
            canvas.restore_region(self._background)
        for a in dynamic:
            if a.get_visible():
                fig.draw_artist(a)
        self._send()

    def _send(self):
        from PIL import Image

        buf = io.BytesIO()  # (RGB: the background is opaque)
        rgb = np.ascontiguousarray(np.asarray(self.figure.canvas.buffer_rgba())[..., :3])
        Image.fromarray(rgb).save(buf, format="png", compress_level=1)
        self.image.value = buf.getvalue()


def rescale(*axes):
    """The y limits of ``axes`` (time series: x stays) refitted to their changed line data,
    on round tick values; the old ones are kept while they hold the new data and it fills
    most of them (so that a small change keeps them, and the redraw can skip the axes)."""
    import matplotlib as mpl

    with mpl.rc_context({"axes.autolimit_mode": "round_numbers"}):
        for ax in axes:
            o0, o1 = ax.get_ylim()
            ax.relim()
            ax.autoscale_view(scalex=False)
            n0, n1 = ax.get_ylim()
            if o0 <= n0 and n1 <= o1 and n1 - n0 >= 0.6 * (o1 - o0):
                ax.set_ylim(o0, o1, auto=None)  # (auto=None: still autoscaled next time)


def legends(*axes):
    return [lg for lg in (ax.get_legend() for ax in axes) if lg is not None]
