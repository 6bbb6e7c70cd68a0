"""jaxship tests (a package, so `from tests.mss_container import ...` works under plain pytest too)."""
