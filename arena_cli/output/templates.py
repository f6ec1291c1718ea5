"""The files of arena_cli/output/assets (page templates, the player's script, style sheets)
and how a page is made of them: every {{name}} of a template filled in one pass, and data
embedded as JSON that is safe inside a <script> element."""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from importlib import resources
from typing import Any

ASSETS = "assets"


def asset_text(name: str) -> str:
    """A file of arena_cli/output/assets (a template, the player's script, a style sheet)."""
    return (resources.files("arena_cli.output") / ASSETS / name).read_text(encoding="utf-8")


def json_for_script(data: Any) -> str:
    """JSON that is safe inside a <script> element: no `</script>`, `<!--` or `&` survives."""
    text = json.dumps(data, separators=(",", ":"), ensure_ascii=False)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def fill_template(template: str, values: Mapping[str, str]) -> str:
    """Replace every {{name}} in one pass (a value that holds "{{x}}" is left as it is)."""

    def value(m: re.Match[str]) -> str:
        if m.group(1) not in values:
            raise KeyError(f"template placeholder {{{{{m.group(1)}}}}} has no value")
        return values[m.group(1)]

    return re.sub(r"\{\{(\w+)\}\}", value, template)
