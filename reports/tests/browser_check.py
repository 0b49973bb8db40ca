"""Opens a hydrobench report in Debian's headless Chromium (through chromedriver) and checks
that every image loaded, the tables are there, and a hostile note shows as text without any
script running.

Usage: browser_check.py INDEX_HTML EXPECTED_IMAGES HOSTILE_NOTE
Env:   HYDROBENCH_CHROMIUM (default /usr/bin/chromium),
       HYDROBENCH_CHROMEDRIVER (default /usr/bin/chromedriver).
Exit 0 when every check passes; 1 with one line per failed check; 2 when a tool is missing.
Run by reports/tests/browser.rs.
"""

import json
import os
import pathlib
import sys
import tempfile

try:
    from selenium import webdriver
    from selenium.common.exceptions import NoAlertPresentException
    from selenium.webdriver.chrome.service import Service
except ImportError as e:  # pragma: no cover - reported to the Rust test
    print(f"selenium is not installed for {sys.executable}: {e}; "
          f"install it with `{sys.executable} -m pip install selenium`")
    sys.exit(2)

CHECK_JS = r"""
const note = arguments[0];
const imgs = Array.from(document.images);
const cells = Array.from(document.querySelectorAll('td, th, figcaption'));
const rows = id => { const t = document.getElementById(id); return t ? t.rows.length : -1; };
return {
  title: document.title,
  images: imgs.length,
  broken: imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.alt),
  widths: imgs.map(i => i.naturalWidth),
  scripts: document.querySelectorAll('script').length,
  injected_imgs: document.querySelectorAll('img[src="x"]').length,
  note_cells: cells.filter(c => c.textContent.includes(note)).length,
  pwned: typeof window.__pwned !== 'undefined',
  table1_rows: rows('table1-table'),
  table2_rows: rows('table2-table'),
  energy_rows: rows('energy-table'),
  flags_rows: rows('flags-table'),
  inputs_rows: rows('inputs-table'),
};
"""


def main() -> int:
    if len(sys.argv) != 4:
        print(__doc__)
        return 2
    index = pathlib.Path(sys.argv[1]).resolve()
    expected_images = int(sys.argv[2])
    note = sys.argv[3]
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
            alert = None
            try:
                alert = driver.switch_to.alert.text
            except NoAlertPresentException:
                pass
            r = driver.execute_script(CHECK_JS, note)
        finally:
            driver.quit()
    failures = []
    if alert is not None:
        failures.append(f"a script ran: alert({alert!r}) is open")
    if r["images"] != expected_images:
        failures.append(f"expected {expected_images} images, found {r['images']}")
    if r["broken"]:
        failures.append(f"images not loaded: {r['broken']}")
    if r["scripts"]:
        failures.append(f"{r['scripts']} <script> element(s) in the DOM")
    if r["injected_imgs"]:
        failures.append("the note's <img> became an element")
    if r["title"] == "pwned" or r["pwned"]:
        failures.append("an event handler from the note ran")
    if r["note_cells"] < 1:
        failures.append("the hostile note is not shown as text")
    for key, rows in (("table1_rows", 16), ("table2_rows", None), ("energy_rows", None),
                      ("flags_rows", None), ("inputs_rows", None)):
        if r[key] < 0:
            failures.append(f"{key[:-5]} table missing")
        elif rows is not None and r[key] != rows:
            failures.append(f"{key[:-5]} table has {r[key]} rows, expected {rows}")
    print(json.dumps(r, ensure_ascii=False))
    for f in failures:
        print(f"FAILED: {f}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
