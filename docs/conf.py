"""Sphinx configuration of the mcerosion documentation.

Build: ``python -m sphinx -W --keep-going -b html docs docs/_build/html`` (the ``docs`` extra of
``pyproject.toml``). Warnings are errors in CI (``.ci/run``): a broken reference, a docstring
that does not render or a gallery example that fails stops the build.
"""

import os
import sys
import types
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
# The gallery's examples and the API pages run the package on the CPU, two threads at most.
os.environ.setdefault("MCEROSION_THREADS", "2")
os.environ.setdefault("JAX_PLATFORMS", "cpu")

import mcerosion  # noqa: E402

# autosummary imports every submodule it finds; the two ``__main__`` modules would run the
# command line (``python -m mcerosion``) and the solver benchmark. Stand-ins marked as mocks
# are imported instead, and autosummary leaves them out.
for _name in ("mcerosion.__main__", "mcerosion.studies.solver_benchmark.__main__"):
    _stand_in = types.ModuleType(_name)
    _stand_in.__sphinx_mock__ = True
    sys.modules[_name] = _stand_in

project = "mcerosion"
author = "the mcerosion developers"
copyright = "2026, the mcerosion developers"
release = mcerosion.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "auto_examples/*.ipynb",
                    "auto_examples/*.py", "auto_examples/*.zip", "auto_examples/*.json",
                    "auto_examples/*.md5", "auto_examples/*.codeobj.json",
                    "check_links.py", "sg_execution_times.rst"]
templates_path = ["_templates"]

# Every reference must resolve (a broken one is a warning, and warnings are errors in CI).
# Only names of other projects, which no inventory can be fetched for offline, are let through.
nitpicky = True
nitpick_ignore_regex = [
    (r"py:.*", r"(numpy|np|jax|sksundae|jnp|jaxtyping|xarray|xr|dask|distributed|matplotlib|scipy|"
               r"diffrax|optimistix|numba|pathlib|typing|collections|concurrent|"
               r"threading|argparse|io|os|enum|dataclasses|contextlib|signal|tomllib)(\..*)?"),
    (r"py:.*", r"(int|float|str|bool|bytes|dict|list|tuple|set|object|None|callable|"
               r"Callable|Iterable|Iterator|Sequence|Mapping|Any|Path|ndarray|Array|"
               r"ArrayLike|Exception|ValueError|TypeError|RuntimeError|KeyError|type)"),
]

# -- MyST ----------------------------------------------------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# -- autodoc, autosummary, numpydoc --------------------------------------------------------
# The API pages: one per module, written from the modules' __all__ (docs/api_pages.py).
sys.path.insert(0, str(Path(__file__).resolve().parent))
import api_pages  # noqa: E402

API_MODULES = api_pages.write(Path(__file__).resolve().parent / "api" / "generated")
API_EXPORTS = set(mcerosion.__all__)
autosummary_generate = False
autodoc_default_options = {"members": True, "no-value": True}
autodoc_member_order = "bysource"
autodoc_typehints = "none"                 # the docstrings state types and units
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_attributes_as_param_list = False

# -- sphinx-gallery --------------------------------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "ignore_pattern": r"(make_synthetic|__init__)\.py",
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    # a failing example fails the build
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    # MCEROSION_DOCS_RERUN=0 keeps the results of unchanged examples from the last build
    "run_stale_examples": os.environ.get("MCEROSION_DOCS_RERUN", "1") != "0",
    "matplotlib_animations": False,
    "image_scrapers": ("matplotlib",),
}

# -- HTML ------------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"mcerosion {release}"
html_static_path: list[str] = []  # no static files of our own (an empty folder is not in git)
html_theme_options = {
    "navbar_align": "left",
    "show_toc_level": 2,
    "navigation_with_keys": False,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version", "theme-version"],
}
html_show_sourcelink = False
html_context = {"default_mode": "light"}


def _python_object(path, module=None):
    """The object ``path`` names, absolute or inside ``module``; None if there is none."""
    import importlib

    for base in ([module] if module else []) + [None]:
        full = f"{base}.{path}" if base else path
        parts = full.split(".")
        for i in range(len(parts), 0, -1):
            try:
                obj = importlib.import_module(".".join(parts[:i]))
            except ImportError:
                continue
            try:
                for attr in parts[i:]:
                    fields = getattr(obj, "__dataclass_fields__", {})
                    obj = fields[attr] if attr in fields else getattr(obj, attr)
            except AttributeError:
                break
            return obj
    return None


def _resolve_reference(app, env, node, contnode):
    """References the Python domain does not find by itself.

    In order: a name ``mcerosion`` (or a package) re-exports, resolved to where it is defined
    and documented; a short name (``integrator_rtol``, ``problems.FIELDS``) that exactly one
    documented object ends with; and a name that exists in the code but has no entry of its own
    (a module constant, a private helper), shown as code without a link. A name that exists
    nowhere stays a warning, so that a broken reference fails the build.
    """
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "").lstrip(".~")
    domain = env.get_domain("py")

    def resolve(full):
        return domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], full, node,
                                   contnode)

    module, _, name = target.rpartition(".")
    if module in API_MODULES and name:
        try:
            full = api_pages.canonical(module, name)
        except AttributeError:
            full = target
        if full != target:
            found = resolve(full)
            if found is not None:
                return found
    types = set(domain.objtypes_for_role(node["reftype"]) or ())
    matches = [key for key, entry in domain.objects.items()
               if key.endswith("." + target) and (not types or entry.objtype in types)]
    here = node.get("py:module") or ""
    if len(matches) > 1 and here:
        # the candidates nearest the referring module: the longest common dotted prefix
        def shared(key):
            a, b = key.split("."), here.split(".")
            n = 0
            while n < min(len(a), len(b)) and a[n] == b[n]:
                n += 1
            return n
        best = max(shared(key) for key in matches)
        matches = [key for key in matches if shared(key) == best]
    if not matches:
        matches = [key for key in domain.objects if key.endswith("." + target)]
    if len(matches) == 1:
        found = resolve(matches[0])
        if found is not None:
            return found
    head, _, rest = target.partition(".")
    parts = target.split(".")
    if len(parts) > 2 and parts[0] == "mcerosion" and parts[1] in API_EXPORTS:
        # mcerosion.RuptureResult.solver: a member of a re-exported class
        target = api_pages.canonical("mcerosion", parts[1]) + "." + ".".join(parts[2:])
        found = resolve(target)
        if found is not None:
            return found
    contexts = [node.get("py:module")]
    if node.get("py:module") and node.get("py:class"):
        contexts.append(f"{node['py:module']}.{node['py:class']}")
    doc = node.get("refdoc", "")
    if doc.startswith("api/generated/"):
        contexts.append(doc[len("api/generated/"):])
    # numpydoc's sections lose the module a docstring belongs to: any module of the package
    for context in contexts + [None] + sorted(API_MODULES):
        if _python_object(target, context) is not None:
            return contnode
    return None


def _module_tables(app, what, name, obj, options, lines):
    """A package docstring's "Modules" block (````name``  text``, text continued in its column)
    as a list, which docutils reads whatever the column widths."""
    if what != "module":
        return
    out, i = [], 0
    while i < len(lines):
        line = lines[i]
        if line.strip() == "Modules" and i + 1 < len(lines) and set(lines[i + 1].strip()) == {"-"}:
            out += [".. rubric:: Modules", ""]
            i += 2
            while i < len(lines) and lines[i].strip():
                entry = lines[i]
                if entry.startswith("``"):
                    head, _, text = entry.partition("`` ")
                    out.append(f"- {head}``: {text.strip()}")
                else:
                    out.append("  " + entry.strip())
                i += 1
            out.append("")
            continue
        out.append(line)
        i += 1
    lines[:] = out


def setup(app):
    app.connect("missing-reference", _resolve_reference)
    app.connect("autodoc-process-docstring", _module_tables, priority=400)
