"""The generated blocks' markers: found with their parameters, and only their bodies replaced."""

import pytest

from repro.errors import ReproError
from repro.report import markers

PAGE = """# A page

Some prose.

<!-- report: table1 profile=paper runs=30 -->

| old | table |

<!-- /report -->

More prose, then a second block.
<!-- report: audit -->
<!-- /report -->
"""


def test_blocks_are_found_with_their_names_parameters_and_bodies():
    first, second = markers.blocks(PAGE, "page.md")
    assert (first.line, first.name, first.params) == (5, "table1",
                                                       {"profile": "paper", "runs": "30"})
    assert first.spec == "table1 profile=paper runs=30"
    assert first.body == "\n| old | table |\n\n"
    assert (second.line, second.name, second.params, second.body) == (12, "audit", {}, "")


def test_replacing_changes_only_the_bodies_given():
    found = markers.blocks(PAGE, "page.md")
    assert markers.replace(PAGE, found, {}) == PAGE
    made = markers.replace(PAGE, found, {12: markers.body("| new |")})
    assert made == PAGE.replace("<!-- report: audit -->\n",
                                "<!-- report: audit -->\n\n| new |\n\n")
    again = markers.blocks(made, "page.md")
    assert [b.body for b in again] == [found[0].body, "\n| new |\n\n"]


@pytest.mark.parametrize(("text", "named"), [
    ("<!-- report: audit -->\nno end\n", "page.md:1"),
    ("<!-- report: audit -->\n<!-- report: audit -->\n<!-- /report -->\n", "page.md:2"),
    ("x\n<!-- /report -->\n", "page.md:2"),
    ("<!-- report: table1 runs -->\n<!-- /report -->\n", "'runs'"),
    ("<!-- report: table1 runs=1 runs=2 -->\n<!-- /report -->\n", "runs is given twice"),
])
def test_a_malformed_block_is_one_error_naming_its_line(text, named):
    with pytest.raises(ReproError, match=named):
        markers.blocks(text, "page.md")
