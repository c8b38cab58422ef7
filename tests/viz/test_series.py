"""Long series thinned for plotting."""

import numpy as np


def test_plots_keep_the_envelope_of_long_series():
    """Thinned for drawing: every bucket's extremes stay, gaps (NaN) stay gaps, short series are untouched."""
    from rehabkit.viz._series import envelope

    t = np.arange(60_000) * 1e-3
    y = np.sign(np.sin(2 * np.pi * 400 * t)) * 12.0  # a command chattering between the rails
    y[30_000:30_500] = np.nan
    tt, yy = envelope(t, y, 4000)
    assert len(tt) <= 4000 and np.all(np.diff(tt) > 0)
    assert np.nanmax(yy) == 12.0 and np.nanmin(yy) == -12.0 and np.isnan(yy).any()
    short_t, short_y = envelope(t[:100], y[:100], 4000)
    assert short_t is not None and np.array_equal(short_y, y[:100])
