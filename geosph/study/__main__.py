"""``python -m geosph.study FILE -d DIR``: the same as ``geosph study``."""
import sys

from .cli import main

sys.exit(main())
