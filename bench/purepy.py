"""Run a numba kernel as plain Python, to measure what compilation buys.

``pure_python(dispatcher)`` returns an ordinary Python function built from the dispatcher's
own source (``dispatcher.py_func``): the same code object, but with a copy of its module
globals in which every numba dispatcher is replaced, recursively, by its pure-Python
rebuild. Nothing is reimplemented, so the benchmark compares one implementation with
itself, compiled and interpreted.

Rebuilds are memoised per call tree: each kernel is rebuilt once, and the kernels of one
module share one rebuilt globals dict, so mutually recursive kernels and kernels imported
into several modules work. The original module globals are never modified.

Example
-------
>>> from antislip.model.integrate import simulate_open_loop
>>> slow = pure_python(simulate_open_loop)   # doctest: +SKIP
>>> slow(s0, torques, dist, p, 0, field, 0.01, 2)  # same result, interpreted  # doctest: +SKIP
"""

from __future__ import annotations

import types
from collections.abc import Callable
from typing import Any

from numba.core.dispatcher import Dispatcher


def is_dispatcher(obj: object) -> bool:
    """True for a numba-compiled function (``@njit``, ``@jit``)."""
    return isinstance(obj, Dispatcher)


def pure_python(
    dispatcher: Any,
    _funcs: dict[int, types.FunctionType] | None = None,
    _globals: dict[int, dict[str, Any]] | None = None,
) -> Callable[..., Any]:
    """The pure-Python version of ``dispatcher``, with every numba callee also pure Python.

    Parameters
    ----------
    dispatcher : numba Dispatcher
        An ``@njit`` function.

    Returns
    -------
    function
        A plain function with the dispatcher's code, defaults and name.
    """
    if not is_dispatcher(dispatcher):
        raise TypeError(f"{dispatcher!r} is not a numba dispatcher")
    funcs = {} if _funcs is None else _funcs
    new_globals_by_module = {} if _globals is None else _globals
    key = id(dispatcher)
    if key in funcs:
        return funcs[key]

    py = dispatcher.py_func
    old_globals = py.__globals__
    gkey = id(old_globals)
    fresh = gkey not in new_globals_by_module
    if fresh:
        new_globals_by_module[gkey] = dict(old_globals)
    new_globals = new_globals_by_module[gkey]

    func = types.FunctionType(
        py.__code__, new_globals, py.__name__, py.__defaults__, py.__closure__
    )
    func.__kwdefaults__ = py.__kwdefaults__
    func.__doc__ = py.__doc__
    func.__qualname__ = py.__qualname__
    func.__module__ = py.__module__
    # Registered before the globals are filled, so recursion through them finds it.
    funcs[key] = func

    if fresh:
        for name, value in old_globals.items():
            if is_dispatcher(value):
                new_globals[name] = pure_python(value, funcs, new_globals_by_module)
    return func
