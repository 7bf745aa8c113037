"""``python -m hybridplan.schemas``: write the bundled schemas again from the code."""

from __future__ import annotations

from .build import write_all

if __name__ == "__main__":
    for path in write_all():
        print(path)
