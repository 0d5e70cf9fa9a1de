"""Protocol texts as paragraphs: YAML block text keeps its line breaks, a page should not."""

from __future__ import annotations

import re


def paragraphs(text: str) -> list[str]:
    """Blank lines separate paragraphs; single line breaks inside one become spaces."""
    return [" ".join(p.split()) for p in re.split(r"\n\s*\n", text.strip()) if p.strip()]
