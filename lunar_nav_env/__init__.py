"""lunar-nav: Gymnasium environments for lunar micro-rover navigation."""

from __future__ import annotations
