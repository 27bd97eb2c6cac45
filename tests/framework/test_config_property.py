"""Property tests: no config text, however malformed, raises anything but ConfigError."""

from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bvs.config import Config
from bvs.errors import ConfigError
from bvs.modulespec import specs_from_config

_DIR = Path(tempfile.mkdtemp(prefix="bvs-config-prop-"))  # the strategies name files in it
atexit.register(shutil.rmtree, _DIR, ignore_errors=True)
(_DIR / "good.conf").write_text("[inc]\nv = 1\n", encoding="utf-8")
(_DIR / "loop.conf").write_text("source loop.conf\n", encoding="utf-8")
(_DIR / "binary.conf").write_bytes(b"\xff\xfe\x00[a]\n")
(_DIR / "adir").mkdir(exist_ok=True)

TOKENS = st.sampled_from([
    "[", "]", "=", "+=", "+", "#", ",", "'", '"', " ", "\t", "\n", "\r", "\x00", "\\",
    "source ", "source", "Source ", "sourceDir", "[bvs]", "modules", "key", "KEY", "a b",
    "true", "on", "0x", "é", "\u2028", "\x85", "\ud800", "😀",
    "source good.conf", "source loop.conf", "source binary.conf", "source adir",
    "source missing.conf", f"source {_DIR}/good.conf", "source ../", "source \x00",
])
TEXT = st.lists(st.one_of(TOKENS, st.text(max_size=8)), max_size=40).map("".join)


def _only_config_errors(fn) -> None:
    try:
        fn()
    except ConfigError:
        pass


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(TEXT)
def test_random_text_from_string(text):
    def parse():
        cfg = Config.from_string(text, name="<prop>", base_dir=str(_DIR))
        cfg.as_dict()
        for sec, key, _ in cfg.items():
            for tp in (str, int, float, bool, list[str], list[int]):
                try:
                    cfg.get(sec, key, tp)
                except ConfigError:
                    pass
        specs_from_config(cfg)

    _only_config_errors(parse)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=200))
def test_random_bytes_from_file(data):
    path = _DIR / "random.conf"
    path.write_bytes(data)
    _only_config_errors(lambda: Config.from_file(path))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(TEXT)
def test_random_text_as_file_with_sources(text):
    path = _DIR / "text.conf"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    _only_config_errors(lambda: Config.from_file(path))


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=30))
def test_random_override_assignments(text):
    cfg = Config()
    _only_config_errors(lambda: cfg.set(text))
