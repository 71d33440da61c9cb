"""The self-contained HTML page: meshcat's ``static_html`` plus a frame-seeking script."""

from __future__ import annotations

import json
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["SEEK_SCRIPT", "with_seek_script"]

SEEK_SCRIPT = """<script>
// exo-pin: page.html#frame=I (or #t=SECONDS) shows sample I (or time t) paused.
(function () {
  var times = __TIMES__;
  function wanted() {
    var m = /[#&](frame|t)=([-+0-9.eE]+)/.exec(window.location.hash);
    if (!m) { return null; }
    var v = parseFloat(m[2]);
    if (m[1] === "frame") {
      return times[Math.max(0, Math.min(times.length - 1, Math.round(v)))];
    }
    return v;
  }
  function seek(repeats) {
    var t = wanted();
    if (t === null) { return; }
    var a = viewer.animator;
    if (a.actions.length > 0) {
      a.pause();
      a.seek(t);
      a.display_progress(t);
    }
    // Scene commands arrive asynchronously: seek again for a while so that none lands after.
    if (repeats > 0) { setTimeout(function () { seek(repeats - 1); }, 100); }
  }
  seek(20);
  window.addEventListener("hashchange", function () { seek(0); });
})();
</script>"""


def with_seek_script(html: str, times_s: Sequence[float] | NDArray[np.float64]) -> str:
    """``html`` with the script that opens ``page.html#frame=I`` (or ``#t=T``) paused there."""
    script = SEEK_SCRIPT.replace("__TIMES__", json.dumps([float(t) for t in times_s]))
    return html.replace("</body>", script + "\n</body>", 1)
