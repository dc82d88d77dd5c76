"""The service's dashboard in headless Chromium: the projects page, a project's index (the
latest verdict per case, solver and machine on each branch, in colour and in words) and, after
an upload that made a metric worse, the alert on the alerts page, which is linked from the
index; the case page (a figure per gated metric and the stepping time) and the comparison of
two branches, both reached by links from the index; the scoreboard, once a second resolution
is stored, with its error-cost figures. Every page answers 200 and fetches nothing
from elsewhere."""

import xarray as xr

from service_support import Server, clone, real_run  # noqa: F401  (a fixture)
from sphbench.service import client


def _status(browser) -> int:
    """The HTTP status of the page shown (Chromium's navigation timing records it)."""
    return browser.execute_script("return performance.getEntriesByType('navigation')[0].responseStatus")


def test_the_dashboard_shows_verdicts_and_an_alert_in_chromium(real_run, tmp_path, browser):
    server = Server(f"sqlite:///{tmp_path / 'service.db'}")
    try:
        token = server.token("demo")
        for folder, scale, branch in (("a", None, "main"), ("b", {"pressure_rel_l2": 10.0}, "main"),
                                      ("c", None, "feature")):
            data = clone(real_run, tmp_path / folder, scale=scale).read_bytes()
            assert client.post(server.url, "demo", token, data, branch, "abcdef12").kind == "stored"
        browser.get(server.url + "/")
        (link,) = browser.find_elements("css selector", "a[href='/projects/demo']")
        link.click()
        assert browser.title == "demo: latest verdicts"
        headings = [h.text for h in browser.find_elements("css selector", "h2")]
        assert headings == ["branch feature compare with main scoreboard", "branch main scoreboard"]
        cells = browser.find_elements("css selector", "td.fail")
        assert len(cells) == 2 and all(c.text.startswith("FAIL") for c in cells)
        colour = cells[0].value_of_css_property("background-color")
        assert colour.startswith("rgba(246, 208, 208") or colour == "rgb(246, 208, 208)", colour
        browser.find_element("link text", "1 alert").click()
        assert browser.title == "demo: alerts"
        text = browser.find_element("css selector", "table").text
        assert "accuracy alert" in text and "pressure_rel_l2" in text and "standard deviations above" in text
        resources = browser.execute_script("return performance.getEntriesByType('resource').map(e => e.name)")
        assert resources == []  # nothing fetched: no script, style sheet, font or image from anywhere
        browser.save_screenshot(str(tmp_path / "alerts.png"))

        for link, title in (("hydrostatic", "demo: hydrostatic"), ("compare with main", "demo: branch main against feature")):
            browser.get(server.url + "/projects/demo")
            browser.find_elements("link text", link)[0].click()
            assert browser.title == title
            assert _status(browser) == 200
            assert browser.find_elements("css selector", "svg")
            if link != "hydrostatic":  # main's newest run is the worse one: feature's is better
                assert [c.text for c in browser.find_elements("css selector", "td.pass")][:1] == ["better"]
            assert browser.execute_script("return performance.getEntriesByType('resource').length") == 0
            browser.save_screenshot(str(tmp_path / f"{link.replace(' ', '_')}.png"))
        browser.get(server.url + "/projects/demo/cases/hydrostatic")
        figures = browser.find_elements("css selector", "svg")
        assert len(figures) >= 2 and all(f.size["width"] > 300 for f in figures)
        assert browser.find_elements("css selector", "svg a circle")  # the points, each a link to its run

        # the same column at a second resolution (its overrides say 20 across): an error-cost curve
        with xr.open_dataset(real_run) as ds:
            finer = ds.attrs["overrides"].replace("particles_across\" = 10", "particles_across\" = 20")
        assert "= 20" in finer
        data = clone(real_run, tmp_path / "d", scale={"pressure_rel_l2": 0.5}, attrs={"overrides": finer}).read_bytes()
        assert client.post(server.url, "demo", token, data, "main", "abcdef12").kind == "stored"
        browser.get(server.url + "/projects/demo")
        browser.find_elements("link text", "scoreboard")[0].click()
        assert browser.title == "demo: scoreboard" and _status(browser) == 200
        assert browser.find_element("css selector", "table").text.startswith("solver hydrostatic")
        figures = browser.find_elements("css selector", "svg")
        assert figures and all(f.size["width"] > 300 for f in figures)
        assert browser.execute_script("return performance.getEntriesByType('resource').length") == 0
        browser.save_screenshot(str(tmp_path / "scoreboard.png"))
    finally:
        server.stop()
