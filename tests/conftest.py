"""Settings every test shares."""

import os

# pytest-xdist already runs the tests on every core: experiments started by a test (and the chapters' kernels,
# which inherit this) train in their own process unless a test asks for a pool (engine.EngineSpec(workers=N)).
os.environ.setdefault("HRL_TEACH_WORKERS", "1")
