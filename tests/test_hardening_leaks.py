"""Per-connection state the server must not keep once the connection is gone (the soak benchmark's
RSS must level off): seat tokens of seats left or forfeited in a match that lives on."""

import pytest

from topowrestle.match import MatchLogic, Settings, build_logic
from topowrestle.match.manager import MatchManager

pytestmark = pytest.mark.unit

SETTINGS = Settings()


@pytest.fixture(scope="module")
def logic() -> MatchLogic:
    return build_logic(SETTINGS)


class Recorder:
    """A connection as the match sees it: keeps what it is sent."""

    def __init__(self) -> None:
        self.messages = []

    def deliver(self, message) -> None:
        self.messages.append(message)

    def close(self, code, message) -> None:
        pass


async def test_a_long_lived_match_forgets_the_tokens_of_seats_left(logic):
    manager = MatchManager(SETTINGS, logic)
    runner = manager.create()
    stays = Recorder()
    kept = await runner.join(stays, "player", 0, "stays")
    manager.remember_token(kept.token, runner.id)
    for k in range(50):  # players come and go in seat 1, as in a public match with a hosted bot
        comer = Recorder()
        result = await runner.join(comer, "player", 1, f"guest {k}")
        manager.remember_token(result.token, runner.id)
        await runner.leave(comer)
    assert len(manager._tokens) <= 2  # seat 0's and at most the last guest's: none piling up
    assert manager.find_by_token(kept.token) is runner  # the held seat's token still resumes
    await manager.stop()
