"""YAML for files arena reads back (maps, baselines): safe, and bounded in size and shape.

`yaml.safe_load` constructs no objects, but it still accepts a 600-byte file whose aliases
expand to billions of nodes when the data is printed or walked, and a deeply nested one that
overflows the recursive composer. arena's files need neither: aliases are refused, nesting is
capped, and so is the file's size.
"""

from __future__ import annotations

from typing import Any

import yaml

from arena_cli.base.limits import MAX_FILE_BYTES, MAX_YAML_DEPTH


class YamlRefused(ValueError):
    """The text is not YAML, or not YAML that an arena file may be. `at` is ':line:col'."""

    def __init__(self, message: str, at: str = "") -> None:
        super().__init__(message)
        self.at = at


MAX_NUMBER_CHARS = 40  # an integer (or sexagesimal) scalar; 2^64 has 20 digits


class _BoundedLoader(yaml.SafeLoader):
    depth = 0

    def construct_yaml_int(self, node: Any) -> int:
        # a 5,000-digit integer makes Python refuse to print it later (a traceback)
        if len(str(node.value)) > MAX_NUMBER_CHARS:
            raise YamlRefused(
                f"a number of more than {MAX_NUMBER_CHARS} characters", _at(node.start_mark)
            )
        return super().construct_yaml_int(node)

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            mark = self.peek_event().start_mark
            raise YamlRefused("aliases (*name) are not allowed in arena files", _at(mark))
        self.depth += 1
        try:
            if self.depth > MAX_YAML_DEPTH:
                mark = self.peek_event().start_mark
                raise YamlRefused(f"nested deeper than {MAX_YAML_DEPTH} levels", _at(mark))
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1


_BoundedLoader.add_constructor("tag:yaml.org,2002:int", _BoundedLoader.construct_yaml_int)


def _at(mark: Any) -> str:
    return f":{mark.line + 1}:{mark.column + 1}" if mark is not None else ""


def load(raw: bytes) -> Any:
    """Parse one YAML document; raise YamlRefused with one line on anything unacceptable."""
    if len(raw) > MAX_FILE_BYTES:
        raise YamlRefused(f"{len(raw):,} bytes, over the {MAX_FILE_BYTES:,}-byte limit")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise YamlRefused("not UTF-8 text") from None
    loader = _BoundedLoader(text)
    try:
        return loader.get_single_data()
    except yaml.YAMLError as exc:
        problem = getattr(exc, "problem", None) or "invalid YAML"
        at = _at(getattr(exc, "problem_mark", None))
        raise YamlRefused(f"not valid YAML ({problem})", at) from None
    finally:
        loader.dispose()
