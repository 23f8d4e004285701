"""Message validation (``Protocol.decode``) on the edge cases a hostile client tries: display names with
invisible format characters, msgpack's timestamp extension (a live join with such a name:
tests/test_hardening_ws.py)."""

import sys
import unicodedata

import msgpack
import pytest

from topowrestle.match.errors import ErrorCode, ProtocolError
from topowrestle.match.settings import Settings
from topowrestle.net.protocol import NAME_PATTERN, Protocol
from topowrestle.net.server import GameServer

pytestmark = pytest.mark.unit

HIDDEN = ("Cc", "Cf", "Zl", "Zp")


@pytest.fixture(scope="module")
def protocol() -> Protocol:
    return GameServer(Settings()).protocol


def join(name: str) -> bytes:
    return msgpack.packb({"type": "join", "protocol": 1, "match": "m", "name": name})


def code_of(protocol: Protocol, data: bytes) -> ErrorCode | None:
    try:
        protocol.decode(data)
    except ProtocolError as refusal:
        return refusal.code
    return None


@pytest.mark.parametrize("name", ["evil\u202eexe.gpj", "zero\u200bwidth", "bom\ufeff", "tag\U000e0041", "soft\xadhy",
                                  "line\u2028sep", "nl\n", "c1\x85"])
def test_names_with_control_format_or_separator_characters_are_refused(protocol, name):
    assert code_of(protocol, join(name)) is ErrorCode.BAD_FIELD


@pytest.mark.parametrize("name", ["Ana", "Łukasz Ż", "山田 太郎", "ali 🐻", "عليّ"])
def test_printable_names_in_any_script_pass(protocol, name):
    assert code_of(protocol, join(name)) is None


def test_the_name_rule_covers_every_hidden_code_point_of_this_unicode_version():
    assert unicodedata.unidata_version >= "14.0.0", sys.version
    hidden = [chr(c) for c in range(sys.maxunicode + 1) if unicodedata.category(chr(c)) in HIDDEN]
    passing = [f"U+{ord(c):04X}" for c in hidden if NAME_PATTERN.match(f"a{c}b")]
    assert not passing


@pytest.mark.parametrize("value", [msgpack.Timestamp(0), [1.0, msgpack.Timestamp(5, 7), 0.0]],
                         ids=["field", "in-array"])
def test_the_timestamp_extension_is_malformed_like_every_extension(protocol, value):
    data = msgpack.packb({"type": "walk", "forward": value, "left": 0.0, "turn": 0.0}, datetime=False)
    assert code_of(protocol, data) is ErrorCode.MALFORMED
    other_ext = msgpack.packb({"type": "walk", "forward": msgpack.ExtType(5, b"x"), "left": 0.0, "turn": 0.0})
    assert code_of(protocol, other_ext) is ErrorCode.MALFORMED
