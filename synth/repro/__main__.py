"""``python -m synth.repro``: the reproducibility check's command line (:mod:`.cli`)."""

from .cli import main

raise SystemExit(main())
