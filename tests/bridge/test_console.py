"""The console page in headless Chromium: arming from the page, then its e-stop button stops the robot."""

import threading
import time

import pytest

from tests.bridge.support import TOKEN, odom, open_scan, wait_until
from tests.chromium import launch, require_chromium
from workbench.bridge.client import RobotLink

pytestmark = pytest.mark.browser


class ScriptedRobot(threading.Thread):
    """Sends an open-space scan and odometry at 20 Hz and keeps every command it gets."""

    def __init__(self, url: str) -> None:
        super().__init__(daemon=True)
        self.link = RobotLink(url, TOKEN)
        self.commands: list[tuple[float, dict]] = []
        self.running = True

    def run(self) -> None:
        k = 0
        while self.running:
            k += 1
            self.link.send(odom(0.05 * k))
            self.link.send(open_scan(0.05 * k))
            deadline = time.monotonic() + 0.05
            while (left := deadline - time.monotonic()) > 0:
                msg = self.link.receive(left)
                if msg and msg["type"] == "cmd":
                    self.commands.append((time.monotonic(), msg))

    def stop(self) -> None:
        self.running = False
        self.join(2)
        self.link.close()


@pytest.fixture
def page():
    require_chromium()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = launch(p)
        try:
            yield browser.new_page()
        finally:
            browser.close()


def test_estop_button_stops_the_robot(bridge, page):
    robot = ScriptedRobot(bridge.ws_url)
    robot.start()
    try:
        page.goto(f"{bridge.server.url}/console/#token={TOKEN}")
        page.wait_for_function(
            "() => document.getElementById('link').textContent.startsWith('native')"
        )
        assert TOKEN not in page.url  # the token leaves the address bar
        page.fill("#goal-x", "5")
        page.fill("#goal-y", "0")
        page.click("#goal-form button[type=submit]")
        page.click("#arm")
        wait_until(lambda: any(c["v"] > 0 for _, c in robot.commands), timeout_s=5)
        page.wait_for_function("() => document.body.dataset.status === 'moving'")
        clicked = time.monotonic()
        page.click("#estop")
        page.wait_for_function(
            "() => document.getElementById('safety').textContent.includes('E-STOP')"
        )
        latched = time.monotonic()  # the page shows what the bridge latched
        time.sleep(0.5)
        # Every command from then on is a stop (one command period for one already under way:
        # a loaded machine can take longer than that between the click and the latch).
        after = [c for t, c in robot.commands if t > latched + 0.1]
        assert after and all((c["v"], c["w"], c["status"]) == (0.0, 0.0, "estop") for c in after)
        first_zero = next(t for t, c in robot.commands if t > clicked and c["status"] == "estop")
        assert first_zero <= latched + 0.1  # the robot was stopped by the time the page said so
        page.click("#arm")  # refused while latched: the page says why
        page.wait_for_function(
            "() => document.getElementById('message').textContent.includes('reset')"
        )
        assert bridge.status()["estop"] is True
    finally:
        robot.stop()


def test_console_without_token_asks_for_it(bridge, page):
    page.goto(f"{bridge.server.url}/console/")
    assert page.is_visible("#token")
    page.fill("#token", TOKEN)
    page.click("#token-save")
    page.wait_for_function("() => document.getElementById('safety').textContent === 'disarmed'")
