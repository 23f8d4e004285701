"""Bots: asyncio websocket clients that play through the documented protocol only.

``run_bot(url, match_id, seat=..., kind=...)`` joins (or resumes), plays until the match is over
(and any rematches asked for are played), and returns a ``BotReport``. Kinds: idle, attacker,
escaper, sparring; levels: easy, normal, hard (``topowrestle.bots.brains``). ``topowrestle bot``
runs one from the shell.
"""

from topowrestle.bots.brains import BOT_KINDS, BOT_LEVELS, DEFAULT_LEVEL, LEVELS, Brain, Level, make_brain
from topowrestle.bots.client import GameClient, Poses, ServerRefused
from topowrestle.bots.run import BotReport, play, run_bot

__all__ = ["BOT_KINDS", "BOT_LEVELS", "DEFAULT_LEVEL", "LEVELS", "BotReport", "Brain", "GameClient", "Level", "Poses",
           "ServerRefused", "make_brain", "play", "run_bot"]
