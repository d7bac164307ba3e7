"""Hypothesis settings profiles of the toolkit tests.

``make test`` (``test-pypi`` / ``test-debian``) sets ``HYPOTHESIS_PROFILE=ci``:
derandomised (the examples are a function of the test, so a failure in CI fails
again on every machine and every run), a fixed number of examples, no example
database, and the reproduction blob printed with a failure.  Without the
variable the ``dev`` profile applies (Hypothesis' defaults, random examples and
the local example database, which replays the last failure first).

A test's own ``@settings(max_examples=...)`` still sets its number of examples
in both profiles.
"""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, max_examples=100, database=None,
                          print_blob=True, deadline=None)
settings.register_profile("dev")
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "dev"))
