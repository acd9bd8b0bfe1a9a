"""JSON Merge Patch (RFC 7386, section 2): the one function, on plain JSON values.

An object patch merges member by member: ``null`` removes the member, an object merges
recursively, anything else replaces. A patch that is not an object replaces the whole target.
The inputs are not modified.
"""

from __future__ import annotations

import copy
from typing import Any


def merge_patch(target: Any, patch: Any) -> Any:
    """``target`` with ``patch`` applied as RFC 7386 MergePatch(Target, Patch)."""
    if not isinstance(patch, dict):
        return copy.deepcopy(patch)
    out = copy.deepcopy(target) if isinstance(target, dict) else {}
    for key, value in patch.items():
        if value is None:
            out.pop(key, None)
        else:
            out[key] = merge_patch(out.get(key), value)
    return out
