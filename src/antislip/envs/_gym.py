"""Gymnasium, imported on demand with an install hint (it is the optional ``gym`` extra)."""

from __future__ import annotations

from types import ModuleType


def require_gymnasium() -> ModuleType:
    """The ``gymnasium`` module, or an ImportError saying how to install it."""
    try:
        import gymnasium
    except ImportError as exc:
        raise ImportError("antislip.envs needs Gymnasium: pip install 'antislip[gym]'") from exc
    return gymnasium
