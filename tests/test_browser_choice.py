"""tests/browser.py picks the Chromium of the browser test, or says in one sentence what to install."""

import browser


def test_a_missing_chromium_is_one_clear_sentence(monkeypatch):
    monkeypatch.setenv("CHROMIUM", "/nonexistent/chromium")
    monkeypatch.setattr(browser, "playwright_chromium", lambda: None)
    try:
        browser.find()
    except RuntimeError as exc:
        text = str(exc)
    else:
        raise AssertionError("find() found a browser that does not exist")
    assert text == browser.WHAT_TO_INSTALL
    assert "apt-get install chromium" in text and "playwright install chromium" in text
    assert browser.install(log=lambda *a: None) == 1


def test_debian_chromium_comes_first(monkeypatch, tmp_path):
    fake = tmp_path / "chromium"
    fake.write_text("")
    monkeypatch.delenv("CHROMIUM", raising=False)
    monkeypatch.setattr(browser, "DEBIAN", str(fake))
    assert browser.find() == (str(fake), f"system Chromium {fake}")


def test_playwright_browser_when_there_is_no_system_one(monkeypatch):
    monkeypatch.delenv("CHROMIUM", raising=False)
    monkeypatch.setattr(browser, "DEBIAN", "/nonexistent/chromium")
    monkeypatch.setattr(browser.shutil, "which", lambda name: None)
    monkeypatch.setattr(browser, "playwright_chromium", lambda: "/opt/ms-playwright/chromium/chrome")
    assert browser.find() == (None, "Playwright's managed Chromium /opt/ms-playwright/chromium/chrome")
