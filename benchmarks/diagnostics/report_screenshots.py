"""Screenshots of the report's pages, for looking at them.

    python benchmarks/diagnostics/report_screenshots.py ART [--out DIR] [--walks 2] [--width 1400]

Loads ``ART/report/index.html``, every floor page and the first ``--walks`` walk pages of
each floor in headless Chromium (`pfsurvey.report.browser`) and writes full-page PNGs to
``DIR`` (default ``ART/report-screenshots``), printing for each page the images loaded and
any console errors. Exits 1 when a page has an image that did not load or a console error,
2 when no Chromium is found.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pfsurvey.report.browser import Chromium, find_chromium


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("art", type=Path)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--walks", type=int, default=2, help="walk pages per floor")
    ap.add_argument("--width", type=int, default=1400)
    a = ap.parse_args(argv)
    rep = a.art / "report"
    out = a.out or a.art / "report-screenshots"
    if find_chromium() is None:
        print("no Chromium found (apt-get install chromium, or set $CHROMIUM)", file=sys.stderr)
        return 2
    pages = [rep / "index.html"]
    for floor_page in sorted(rep.glob("buildings/*/*/index.html")):
        pages.append(floor_page)
        pages += sorted(floor_page.parent.glob("walk-*.html"))[: a.walks]
    bad = 0
    with Chromium(width=a.width) as br:
        for p in pages:
            br.open(p)
            imgs = br.eval("Array.from(document.images).map(i => i.complete && i.naturalWidth > 0)")
            errors = br.console_errors()
            name = "_".join(p.relative_to(rep).with_suffix("").parts) + ".png"
            shot = br.screenshot(out / name)
            ok = all(imgs) and not errors
            bad += not ok
            print(
                f"{'ok ' if ok else 'BAD'} {p.relative_to(rep)}: {sum(imgs)}/{len(imgs)} images "
                f"loaded, {len(errors)} console errors -> {shot}"
            )
            for e in errors:
                print(f"    console: {e}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
