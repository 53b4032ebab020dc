"""The compiled code a run needs besides its loop: the statistics of a block of steps
(controller.cosim.stats) and the CSV text of a block of rows (controller.cosim.float_text)."""

from __future__ import annotations

from controller.cosim import aot


def exports() -> dict:
    """The module's functions (aot.Unit's factory)."""
    from controller.cosim import float_text, stats
    return {
        "block_figures": (stats.block_figures, "Tuple((float64[:], float64[:], float64[:], int64[:]))"
                                               "(float64[:, :], int64, float64, float64)"),
        "lay_out": (float_text.lay_out, "int64(float64[:], int64, uint8[:], int32[:], uint8[:])"),
    }


UNIT = aot.Unit("run_common", f"{__name__}:exports", (), "the statistics and the CSV writer")


def load():
    return aot.load(UNIT)
