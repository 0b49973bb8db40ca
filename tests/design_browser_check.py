"""Opens a hydrobench report with a Design section (`hydrobench report --design DIR`) in
Debian's headless Chromium (through chromedriver) and checks the section renders: its
heading, the parameter, figure and constraint tables with their rows, the Pareto figure
loaded, no script.

Usage: design_browser_check.py INDEX_HTML HEADING PARAMETERS CONSTRAINTS
Env:   HYDROBENCH_CHROMIUM (default /usr/bin/chromium),
       HYDROBENCH_CHROMEDRIVER (default /usr/bin/chromedriver).
Exit 0 when every check passes; 1 with one line per failed check; 2 when a tool is missing.
Run by tests/design_cli.rs.
"""

import json
import os
import pathlib
import sys
import tempfile

try:
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
except ImportError as e:  # pragma: no cover - reported to the Rust test
    print(f"selenium is not installed for {sys.executable}: {e}")
    sys.exit(2)

CHECK_JS = r"""
const rows = id => { const t = document.getElementById(id); return t ? t.rows.length : -1; };
const h = document.getElementById('design');
const img = document.querySelector('#design-pareto img');
return {
  heading: h ? h.textContent : null,
  parameters: rows('design-parameters'),
  figures: rows('design-figures'),
  constraints: rows('design-constraints'),
  pareto_width: img ? img.naturalWidth : -1,
  pareto_complete: img ? img.complete : false,
  scripts: document.querySelectorAll('script').length,
};
"""


def main() -> int:
    if len(sys.argv) != 5:
        print(__doc__)
        return 2
    index = pathlib.Path(sys.argv[1]).resolve()
    heading, parameters, constraints = sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    chromium = os.environ.get("HYDROBENCH_CHROMIUM", "/usr/bin/chromium")
    driver_path = os.environ.get("HYDROBENCH_CHROMEDRIVER", "/usr/bin/chromedriver")
    for tool, hint in ((chromium, "chromium"), (driver_path, "chromium-driver")):
        if not os.access(tool, os.X_OK):
            print(f"{tool} not found: install Debian's {hint} (apt-get install -y chromium chromium-driver)")
            return 2
    os.environ.setdefault("SE_OFFLINE", "true")  # never let Selenium Manager fetch a driver
    with tempfile.TemporaryDirectory(prefix="hb-chromium-") as profile:
        opts = webdriver.ChromeOptions()
        opts.binary_location = chromium
        for arg in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                    "--no-first-run", "--disable-background-networking",
                    "--disable-component-update", "--disable-sync",
                    "--disable-dev-shm-usage", f"--user-data-dir={profile}"):
            opts.add_argument(arg)
        driver = webdriver.Chrome(service=Service(executable_path=driver_path), options=opts)
        try:
            driver.get(index.as_uri())
            r = driver.execute_script(CHECK_JS)
        finally:
            driver.quit()
    failures = []
    if r["heading"] != heading:
        failures.append(f"heading {r['heading']!r}, expected {heading!r}")
    # A header row and one row per parameter / figure / constraint.
    for key, want in (("parameters", parameters + 1), ("figures", 3), ("constraints", constraints + 1)):
        if r[key] != want:
            failures.append(f"design-{key} has {r[key]} rows, expected {want}")
    if not (r["pareto_complete"] and r["pareto_width"] > 0):
        failures.append("the Pareto figure did not load")
    if r["scripts"]:
        failures.append(f"{r['scripts']} <script> element(s) in the DOM")
    print(json.dumps(r, ensure_ascii=False))
    for f in failures:
        print(f"FAILED: {f}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
