"""The one HTML template of every report page (reliability, sensitivity run, sensitivity sweeps, index).

A page is a title, an optional lead paragraph, sections of ready HTML (tables and figures built by
the report modules, already escaped) and optionally the run's parameters as a table of dotted keys
(``section.key``, as a config's sections nest them). Text given as
plain strings is escaped by jinja2.
"""
from __future__ import annotations

import json

import jinja2
from markupsafe import Markup

_TEMPLATE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{{ title }}</title>
<style>
body { font-family: system-ui, sans-serif; margin: 2em auto; padding: 0 1em; max-width: 70em; color: #222; }
.id { word-break: break-all; } svg.sym { vertical-align: -0.1em; } small { color: #555; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; font-variant-numeric: tabular-nums; }
th { background: #f4f4f4; font-weight: 600; }
figure { display: inline-block; margin: 0 1em 1em 0; } img { max-width: 100%; }
.verdict { font-size: 1.3em; padding: 0.4em 0.8em; border-radius: 4px; }
.badge { padding: 0 0.4em; border-radius: 3px; font-weight: 600; margin-left: 0.5em; }
.pass { background: #e6f4ea; } .fail { background: #fce8e6; }
.warning { background: #fff4e0; border-left: 4px solid #e69500; padding: 0.3em 0.8em; }
.grid { display: flex; gap: 2em; flex-wrap: wrap; } pre { background: #f8f8f8; padding: 0.5em; overflow-x: auto; }
</style></head><body>
<h1>{{ heading }}</h1>
{% if lead %}<p>{{ lead }}</p>
{% endif %}{% for section in sections %}{{ section }}
{% endfor %}{% if parameters is not none %}<h2>{{ parameters_title }}</h2>
<table class="params"><tr><th>parameter (<code>section.key</code>)</th><th>value</th></tr>
{% for key, value in parameters %}<tr><td><code>{{ key }}</code></td><td class="id">{{ value }}</td></tr>
{% endfor %}</table>
{% endif %}</body></html>
"""

_ENV = jinja2.Environment(autoescape=True, keep_trailing_newline=True, undefined=jinja2.StrictUndefined)
PAGE = _ENV.from_string(_TEMPLATE)


def parameter_rows(parameters: dict, prefix: str = "") -> list[tuple[str, str]]:
    """A run's nested parameters as sorted (dotted key, value) rows; lists and other values as compact JSON.

    >>> parameter_rows({"optimize": {"seed": 2016, "zones": [1, 2]}, "solver": "exact"})
    [('optimize.seed', '2016'), ('optimize.zones', '[1, 2]'), ('solver', 'exact')]
    """
    rows: list[tuple[str, str]] = []
    for key in sorted(parameters, key=str):
        value, name = parameters[key], f"{prefix}{key}"
        if isinstance(value, dict) and value:
            rows.extend(parameter_rows(value, name + "."))
        else:
            rows.append((name, value if isinstance(value, str) else json.dumps(value, ensure_ascii=False, default=str)))
    return rows


def render_page(title: str, heading: str, sections: list[str], *, lead: str = "", parameters: dict | None = None,
                parameters_title: str = "Parameters of the run") -> str:
    """The page: ``sections`` are trusted HTML fragments, every other text is escaped.

    >>> "<h1>a &amp; b</h1>" in render_page("t", "a & b", ["<p>x</p>"])
    True
    """
    return PAGE.render(title=title, heading=heading, lead=lead, sections=[Markup(s) for s in sections],
                       parameters=None if parameters is None else parameter_rows(parameters),
                       parameters_title=parameters_title)
