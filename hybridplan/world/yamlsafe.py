"""Safe YAML loading for the project's input files (worlds, suites)."""

from __future__ import annotations

from typing import Any

import yaml

__all__ = ["StrictLoader", "load_strict"]


class StrictLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses aliases (no billion-laughs blow-up) and duplicate keys."""

    def compose_node(self, parent, index):  # noqa: D102
        if self.check_event(yaml.AliasEvent):
            raise yaml.composer.ComposerError(
                None, None, "YAML aliases (*name) are not allowed", self.peek_event().start_mark
            )
        return super().compose_node(parent, index)

    def construct_mapping(self, node, deep=False):  # noqa: D102
        seen = set()
        for key_node, _ in node.value:
            k = self.construct_object(key_node, deep=True)
            if k in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {k!r}", key_node.start_mark
                )
            seen.add(k)
        return super().construct_mapping(node, deep=deep)


def load_strict(text: str) -> Any:
    """Parse ``text`` with :class:`StrictLoader` (raises ``yaml.YAMLError`` and friends)."""
    return yaml.load(text, Loader=StrictLoader)  # noqa: S506 - a SafeLoader subclass
