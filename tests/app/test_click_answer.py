"""The workbench answers a page's click once what it changed is on its way to that page.

The page holds its frames for a moment after a click on the panel (``client_js.CLICK_HOLD_MS``)
so that its next frame shows the click's answer rather than the states already on their way;
the server's answer (``client_js.answer_click``) ends the hold. It must come after the redraw
that carries the click's change, always (also when the callback fails), and only to the page
that clicked."""

import pytest

from workbench.app.client_js import CLICK_ANSWERED_JS
from workbench.app.server import Workbench


class Page:
    """A client as the server's scripts reach it: what was queued for its page, and whether the
    session's state had been drawn when each script was queued."""

    def __init__(self, wb):
        self.wb = wb
        self.scripts: list[tuple[str, bool]] = []
        self._websock_connection = self

    def add_notification(self, *args, **kwargs) -> None:
        self.scripts.append(("notification", True))

    def queue_message(self, message) -> None:
        drawn = self.wb._drawn_revision == self.wb.session.revision
        self.scripts.append((message.source, drawn))

    @property
    def answers(self) -> list[bool]:
        return [drawn for source, drawn in self.scripts if source == CLICK_ANSWERED_JS]


class Click:
    def __init__(self, client):
        self.client = client


@pytest.fixture
def wb(tmp_path):
    bench = Workbench("office", port=0, out=tmp_path / "out")
    yield bench
    bench.stop()


def test_a_paused_click_is_answered_at_once_after_its_redraw(wb):
    page, other = Page(wb), Page(wb)
    wb.panels.guarded(lambda e: wb.session.run_button("Step"))(Click(page))
    assert page.answers == [True]  # one answer, sent with the step already drawn
    assert other.answers == []


def test_play_is_answered_by_the_first_step_drawn(wb):
    """Playing, the answer waits for the live loop's next redraw: a Play's answer is the robot
    moving, not the panel saying "playing"."""
    page = Page(wb)
    t0 = wb.session.sim.t_s
    wb.panels.guarded(lambda e: wb.session.run_button("Play"))(Click(page))
    assert page.answers == []  # the loop is not running in this test: no step yet
    wb.session.play_step()  # the loop's step (its listener redraws)
    assert wb.session.sim.t_s > t0
    assert page.answers == [True]
    wb.redraw()
    assert page.answers == [True]  # answered once


def test_a_failing_callback_answers_after_the_robot_was_stopped(wb):
    page = Page(wb)
    wb.panels.guarded(lambda e: 1 / 0)(Click(page))
    assert "ZeroDivisionError" in wb.session.error
    assert page.answers == [True]  # the stopped state drawn before the answer
    assert page.scripts[-1][0] == CLICK_ANSWERED_JS  # after the notification too


def test_an_event_without_a_page_is_not_answered(wb):
    """Values set from Python (a test, a script) have no client: nothing to answer."""
    page = Page(wb)
    wb.panels.guarded(lambda e: wb.session.run_button("Step"))(Click(None))
    wb.panels.run_buttons.value = "Step"
    assert page.answers == []
