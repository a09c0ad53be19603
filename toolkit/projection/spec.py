"""Model spec strings: ``NAME[:key=value,...]`` <-> :class:`PerspectiveModel`.

Values are numbers, words (for choices) or vectors written with ``/`` between components
(``eye=0/0/0``), because ``,`` separates the keys. Unknown names or keys are :class:`InputError`
listing the allowed ones.
"""

from __future__ import annotations

import math

from toolkit.errors import InputError

__all__ = ["MODELS", "ALIASES", "parse_model", "format_spec", "model_names", "register_model"]

MODELS: dict[str, type] = {}
ALIASES = {"equidistant": "fisheye", "equirectangular": "equirect", "pinhole": "rectilinear",
           "domemaster": "dome", "cube": "cubemap", "c6x1": "cubemap"}


_CHOICE_ALIASES = {"horizontal-4x3": "horizontal4x3", "horizontal-4×3": "horizontal4x3", "4x3": "horizontal4x3"}


def register_model(cls):
    """Class decorator / function: add ``cls`` (with ``name`` and ``PARAMS``) to :data:`MODELS`."""
    MODELS[cls.name] = cls
    return cls


def model_names() -> list[str]:
    _load()
    return sorted(MODELS)


def _load():
    if not MODELS:
        import toolkit.projection.models  # noqa: F401  (registers every model)


def _parse_value(model: str, key: str, raw: str, kind):
    what, default, extra = kind
    if what == "float":
        try:
            v = float(raw)
        except ValueError:
            raise InputError(f"{model}: {key}={raw!r} is not a number") from None
        if not math.isfinite(v):
            raise InputError(f"{model}: {key}={raw!r} must be finite")
        return v
    if what == "int":
        try:
            return int(raw)
        except ValueError:
            raise InputError(f"{model}: {key}={raw!r} is not an integer") from None
    if what == "str":
        return raw
    if what == "choice":
        raw = _CHOICE_ALIASES.get(raw, raw)
        if raw not in extra:
            raise InputError(f"{model}: {key}={raw!r} unknown (allowed: {', '.join(extra)})")
        return raw
    if what == "vec3":
        parts = raw.split("/")
        try:
            vals = tuple(float(p) for p in parts)
        except ValueError:
            vals = ()
        if len(vals) != 3 or not all(math.isfinite(x) for x in vals):
            raise InputError(f"{model}: {key}={raw!r} must be three numbers separated by '/', e.g. 0/0/1")
        return vals
    raise AssertionError(what)  # pragma: no cover


def parse_model(spec):
    """Parse a spec string (or pass a model through).

    Parameters
    ----------
    spec : str or PerspectiveModel
        ``NAME[:key=value,...]``, e.g. ``"universal:fov=270,k=0.32,l=0.62,s=0.86"``.

    Returns
    -------
    PerspectiveModel

    Raises
    ------
    InputError
        Unknown name or key (the message lists the allowed ones), or a bad value.

    Examples
    --------
    >>> parse_model("fisheye:fov=200").spec()
    'fisheye:fov=200,fov_type=horizontal'
    """
    from toolkit.projection.base import PerspectiveModel

    if isinstance(spec, PerspectiveModel):
        return spec
    _load()
    if not isinstance(spec, str) or not spec.strip():
        raise InputError(f"model spec {spec!r}: expected NAME[:key=value,...] (models: {', '.join(model_names())})")
    text = spec.strip()
    name, _, rest = text.partition(":")
    name = name.strip().lower()
    name = ALIASES.get(name, name)
    if name not in MODELS:
        raise InputError(f"model spec {spec!r}: unknown model {name!r} (allowed: {', '.join(model_names())})")
    cls = MODELS[name]
    kwargs = {}
    for item in filter(None, (p.strip() for p in rest.split(","))):
        key, eq, raw = item.partition("=")
        key = key.strip()
        if not eq:
            raise InputError(f"model spec {spec!r}: {item!r} is not key=value")
        if key not in cls.PARAMS:
            raise InputError(f"model spec {spec!r}: unknown key {key!r} for {name} (allowed: {', '.join(cls.PARAMS)})")
        if key in kwargs:
            raise InputError(f"model spec {spec!r}: key {key!r} given twice")
        kwargs[key] = _parse_value(name, key, raw.strip(), cls.PARAMS[key])
    return cls(**kwargs)


def _fmt(v) -> str:
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, float):
        return repr(int(v)) if v.is_integer() and abs(v) < 1e15 else repr(v)
    if isinstance(v, (tuple, list)):
        return "/".join(_fmt(float(x)) for x in v)
    return str(v)


def format_spec(name: str, params: dict) -> str:
    """``NAME:key=value,...`` with every parameter (floats written exactly)."""
    if not params:
        return name
    return name + ":" + ",".join(f"{k}={_fmt(v)}" for k, v in params.items())
