"""A report page states its run's parameters as a table of dotted keys (section.key), not as raw JSON."""
from pipelines.support.html_page import parameter_rows, render_page


def test_parameters__dotted_keys_with_their_values():
    params = {"optimize": {"max_failure_rate": 1e-4, "driver": "margin", "zones": {"A_Rrp": [0.001, 0.004]}},
              "seed": 2016, "empty": {}}
    assert parameter_rows(params) == [("empty", "{}"), ("optimize.driver", "margin"),
                                      ("optimize.max_failure_rate", "0.0001"), ("optimize.zones.A_Rrp", "[0.001, 0.004]"),
                                      ("seed", "2016")]
    page = render_page("t", "h", [], parameters=params)
    assert "<td><code>optimize.driver</code></td><td class=\"id\">margin</td>" in page
    assert "<pre>" not in page and '"driver"' not in page


def test_parameters__values_are_escaped():
    page = render_page("t", "h", [], parameters={"lot": "<b>A</b>"})
    assert "<b>A</b>" not in page and "&lt;b&gt;A&lt;/b&gt;" in page
