import logging, os, re, time
import pytest
_cur = {"id": "?"}
_f = open(f"/tmp/s46_compiles_{os.getpid()}.txt", "a")
class H(logging.Handler):
    def emit(self, r):
        m = r.getMessage()
        mm = re.search(r"Finished XLA compilation of (.+?) in ([0-9.]+) s", m)
        if mm and float(mm.group(2)) > 0.0:
            _f.write(f"{float(mm.group(2)):8.2f}\t{mm.group(1)[:80]}\t{_cur['id']}\n"); _f.flush()
        if "cache hit" in m.lower() and "persistent" in m.lower():
            _f.write(f"     HIT\t{m[:120]}\t{_cur['id']}\n"); _f.flush()
h = H(); h.setLevel(logging.DEBUG)
lg = logging.getLogger("jax"); lg.addHandler(h); lg.setLevel(logging.DEBUG); lg.propagate = False
def pytest_configure(config):
    import jax
    jax.config.update("jax_log_compiles", True)
@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    _cur["id"] = item.nodeid
    yield
