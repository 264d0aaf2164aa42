"""The service's start-up log names its address: with a socket per worker (SO_REUSEPORT) gunicorn's supervisor
holds none, and its line read 'Listening at:  (PID)'."""

import logging
import re

from gunicorn.config import Config
from live_server import HOST, LiveServer

from hexcot.api import server


def test_the_listening_line_gets_the_address(capfd):
    cfg = Config()
    for key, value in server.gunicorn_options("127.0.0.1", 8123, 1).items():
        cfg.set(key, value)
    log = cfg.logger_class(cfg)
    log.info("Listening at: %s (%s)", "", 4242)  # gunicorn's own call, its listeners empty under reuse_port
    log.info("Listening at: %s (%s)", "http://0.0.0.0:9", 4242)  # a line that has one is left alone
    log.info("Using worker: %s", "uvicorn_worker.UvicornWorker")
    err = capfd.readouterr().err
    assert "Listening at: http://127.0.0.1:8123 (a socket per worker) (4242)" in err
    assert "Listening at: http://0.0.0.0:9 (4242)" in err and "Using worker: uvicorn_worker.UvicornWorker" in err
    assert server.listening_at(["[::1]:8000"]) == "http://[::1]:8000 (a socket per worker)"
    logging.getLogger("gunicorn.error").handlers.clear()


def test_hexcot_serve_logs_where_it_listens(tmp_path):
    with LiveServer(tmp_path / "data") as srv:
        out = srv.output()
    assert re.search(rf"Listening at: http://{re.escape(HOST)}:{srv.port} \(a socket per worker\) \(\d+\)", out), out
    assert "Listening at:  (" not in out
