"""pandas tables of handpose's results, assembled from the arrays the Rust module returns.

Only reshaping happens here (no computation): the layouts are those of the files the
``handpose`` command writes, ``joints.csv`` (wide) and the long marker CSV / ``markers.csv``.
"""

import numpy as np


def _pandas():
    try:
        import pandas
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("to_pandas needs pandas: pip install pandas") from e
    return pandas


def joints_frame(names, times_s, joints):
    """``frame, time_s, <27 DOF>``: one row per frame, as ``joints.csv``."""
    pd = _pandas()
    frames = len(times_s)
    columns = {"frame": np.arange(frames, dtype=np.int64), "time_s": times_s}
    for i, name in enumerate(names):
        columns[name] = joints[:, i]
    return pd.DataFrame(columns)


def markers_frame(names, times_s, positions, status, words):
    """``frame, time_s, marker, x_mm, y_mm, z_mm[, status]``: one row per frame and marker.

    ``status`` is ``None`` (no status column), a bool array (computed or not: ``words`` is
    the word of a computed sample) or an int array of codes into the list ``words``.
    """
    pd = _pandas()
    frames, markers = positions.shape[0], positions.shape[1]
    flat = positions.reshape(frames * markers, 3)
    columns = {
        "frame": np.repeat(np.arange(frames, dtype=np.int64), markers),
        "time_s": np.repeat(np.asarray(times_s), markers),
        "marker": np.tile(np.asarray(names, dtype=object), frames),
        "x_mm": flat[:, 0],
        "y_mm": flat[:, 1],
        "z_mm": flat[:, 2],
    }
    if status is not None:
        status = np.asarray(status).reshape(frames * markers)
        if status.dtype == bool:
            missing = np.isnan(flat[:, 0])
            col = np.where(missing, "missing", np.where(status, words, "observed"))
        else:
            col = np.asarray(words, dtype=object)[status]
        columns["status"] = np.asarray(col, dtype=object)
    return pd.DataFrame(columns)
