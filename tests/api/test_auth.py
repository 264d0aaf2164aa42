"""api.auth and api.ratelimit as units: the token file, roles, the anonymous rule, token buckets."""

import hashlib

import pytest

from hexcot.api.auth import AccessPolicy, TokenFile, is_loopback, new_token, token_hash
from hexcot.api.errors import SettingsError
from hexcot.api.ratelimit import Limit, RateLimiter


def write_tokens(tmp_path, *lines):
    path = tmp_path / "tokens"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_new_token_is_random_and_its_line_holds_only_its_hash():
    token, line = new_token("write")
    other, _ = new_token("write")
    assert token != other and len(token) >= 43  # 256 random bits, URL-safe
    assert line == f"write sha256:{hashlib.sha256(token.encode()).hexdigest()}" and token not in line
    with pytest.raises(SettingsError, match="'role' must be one of"):
        new_token("root")


def test_the_token_file_is_parsed_and_bad_lines_are_named(tmp_path):
    r, rl = new_token("read")
    w, wl = new_token("write")
    a, al = new_token("admin")
    tf = TokenFile.load(write_tokens(tmp_path, "# team tokens", rl, "", f"{wl}  # ci", al))
    assert tf.role_of(r)[0] == "read" and tf.role_of(w)[0] == "write" and tf.role_of(a)[0] == "admin"
    assert tf.role_of("guess")[0] is None and tf.role_of(w)[1] == token_hash(w)
    for bad in (f"root sha256:{'0' * 64}", f"write {w}", "write sha256:abc", f"write sha256:{'A' * 64}"):
        with pytest.raises(SettingsError, match=r"line 2: expected 'ROLE sha256:HEX'"):
            TokenFile.load(write_tokens(tmp_path, rl, bad))
    with pytest.raises(SettingsError, match="no tokens"):
        TokenFile.load(write_tokens(tmp_path, "# nothing"))
    with pytest.raises(SettingsError, match="cannot read it"):
        TokenFile.load(tmp_path / "missing")


def test_roles_nest_and_refusals_say_what_is_needed(tmp_path):
    w, wl = new_token("write")
    r, rl = new_token("read")
    policy = AccessPolicy(TokenFile.load(write_tokens(tmp_path, wl, rl)))
    anon, problem = policy.principal(None, "10.0.0.5")
    assert problem is None and anon.role is None and anon.limit_key == "addr:10.0.0.5"
    assert policy.refusal(anon, "read")[0] == 401  # with a token file, reads need a token too
    reader, _ = policy.principal(f"Bearer {r}", "10.0.0.5")
    assert policy.refusal(reader, "read") is None
    status, message = policy.refusal(reader, "write")
    assert status == 403 and "'write' role" in message and r not in message
    writer, _ = policy.principal(f"bearer {w}", "10.0.0.6")
    assert policy.refusal(writer, "write") is None and policy.refusal(writer, "admin")[0] == 403
    assert writer.id == token_hash(w)[:16] and writer.limit_key == f"token:{writer.id}"
    for header, why in (("Basic abc", "'Bearer <token>'"), ("Bearer", "'Bearer <token>'"), ("Bearer nope", "unknown")):
        who, problem = policy.principal(header, "x")
        assert who.role is None and why in problem


def test_without_a_token_file_anonymous_writes_follow_the_bind_address():
    open_ = AccessPolicy(None, anonymous_writes=True)
    closed = AccessPolicy(None, anonymous_writes=False)
    assert open_.refusal(open_.principal(None, "127.0.0.1")[0], "write") is None
    assert closed.refusal(closed.principal(None, "10.0.0.1")[0], "read") is None
    status, message = closed.refusal(closed.principal(None, "10.0.0.1")[0], "write")
    assert status == 403 and "--token-file" in message and "--allow-anonymous-writes" in message
    assert closed.refusal(closed.principal(None, "x")[0], "admin")[0] == 403
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost") and is_loopback("127.3.4.5")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.2") and not is_loopback("::")


def test_limits_parse_and_name_the_setting():
    assert Limit.parse("x", "10/s") == Limit(10.0, 20)
    assert Limit.parse("x", "6/min burst 3") == Limit(0.1, 3)
    assert Limit.parse("x", "0.5/s") == Limit(0.5, 1)
    for bad in ("10", "ten/s", "10/day", "0/s", "-1/s", "10/s burst"):
        with pytest.raises(SettingsError, match="'x' must be RATE/PERIOD"):
            Limit.parse("x", bad)


def test_a_token_bucket_allows_the_burst_then_the_rate_and_says_when():
    now = [0.0]
    lim = RateLimiter(Limit(rate=2.0, burst=3), clock=lambda: now[0])
    assert [lim.take("a") for _ in range(3)] == [0.0, 0.0, 0.0]
    assert lim.take("a") == pytest.approx(0.5)  # one token refills every 0.5 s
    assert lim.take("b") == 0.0  # other clients have their own bucket
    now[0] += 0.5
    assert lim.take("a") == 0.0 and lim.take("a") > 0
    now[0] += 100.0
    assert [lim.take("a") for _ in range(4)][:3] == [0.0, 0.0, 0.0]  # refilled to the burst, not beyond
