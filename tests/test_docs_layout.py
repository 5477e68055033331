"""docs/layout.md, the contributors' map, names every module and subpackage of ``repro``."""

from testdata import TOP


def test_docs_layout_names_every_module_and_subpackage():
    named = {line.split()[0] for line in (TOP / "docs" / "layout.md").read_text().splitlines()
             if line.startswith("repro/")}
    package = TOP / "repro"
    modules = {f"repro/{p.name}" for p in package.glob("*.py") if not p.name.startswith("__")}
    packages = {f"repro/{p.name}/" for p in package.iterdir() if (p / "__init__.py").exists()}
    assert modules | packages <= named, sorted((modules | packages) - named)
