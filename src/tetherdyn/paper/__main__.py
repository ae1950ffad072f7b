"""``python -m tetherdyn.paper --update-reference FILE...``."""

from . import main

raise SystemExit(main())
