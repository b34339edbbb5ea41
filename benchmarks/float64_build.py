"""Write a float64 copy of warpsph (issue 6, float32 against float64 over a whole run).

    python benchmarks/float64_build.py OUT_DIR     # writes OUT_DIR/warpsph
    PYTHONPATH=OUT_DIR python benchmarks/piping_sweep.py ...   # the same script, run in float64

warpsph is written in float32. Warp types a float literal as float32 and will not mix it with
float64 (``x * 0.5`` with x float64 is a compile error), so a float64 build means retyping every
literal of every kernel. This script does that on the syntax tree of each module (``ast``), so the
float32 source stays the one that is read and maintained, and the float64 copy is always current:

- inside ``@wp.kernel`` / ``@wp.func`` functions and ``@wp.struct`` classes: a float literal ``c``
  becomes ``wp.float64(c)``; a module-level float constant ``C`` (a Python float in the module's
  globals, e.g. ``G_STANDARD = 9.81``) becomes ``wp.float64(C)``; the name ``float`` (annotations,
  casts, ``dtype=float``) becomes ``wp.float64``. Warp folds ``wp.float64(<constant>)`` at compile
  time from the Python value, so the literal keeps all its digits (0.1 is 0.1 in double, not the
  float32 0.1 widened);
- everywhere: ``wp.float32`` -> ``wp.float64``, ``wp.vec2/3/4`` -> ``wp.vec2d/3d/4d``, ``wp.mat22/33``
  -> ``wp.mat22d/33d``, ``np.float32`` -> ``np.float64``, ``dtype=float`` in host calls ->
  ``dtype=wp.float64``, and ``wp.HashGrid(...)`` gets ``dtype=wp.float64``.

The copy's ``warpsph.PRECISION`` is "float64" (the validation scripts record it, and
benchmarks/speed_error.py labels such a series "DEVICE, float64"); a checkpoint is resumed only by
the build that wrote it (checkpoint.restore compares the arrays' dtypes). ``warpsph/io`` is copied
unchanged: USD stores float32 as always, HDF5 stores the arrays as they come (float64 here). Comments
are lost in the copy (``ast.unparse``); line numbers in Warp's error messages refer to the copy.
The copy runs on the CPU and on CUDA; on CUDA a scene with several layers runs with direct launches,
since the grid-descriptor guard that graph capture needs knows the float32 grid's layout only
(neighbors.GridDescriptorGuard refuses another grid). Float constants are looked up in the
installed (float32) package's modules, so build from the package that is imported.
"""

from __future__ import annotations

import argparse
import ast
import importlib
import shutil
from pathlib import Path

SRC = Path(importlib.import_module("warpsph").__file__).resolve().parent

WP_RENAMES = {"float32": "float64", "vec2": "vec2d", "vec3": "vec3d", "vec4": "vec4d",
              "mat22": "mat22d", "mat33": "mat33d", "mat44": "mat44d"}
DEVICE_DECORATORS = {"kernel", "func", "struct"}
UNCHANGED = ("io",)  # subpackages copied as they are


def _wp_attr(name: str) -> ast.Attribute:
    return ast.Attribute(value=ast.Name(id="wp", ctx=ast.Load()), attr=name, ctx=ast.Load())


def _f64(node: ast.expr) -> ast.Call:
    return ast.Call(func=_wp_attr("float64"), args=[node], keywords=[])


def _is_device(node) -> bool:
    """A ``@wp.kernel``/``@wp.func`` function or ``@wp.struct`` class (decorator with or without call)."""
    for d in getattr(node, "decorator_list", []):
        d = d.func if isinstance(d, ast.Call) else d
        if isinstance(d, ast.Attribute) and isinstance(d.value, ast.Name) and d.value.id == "wp" \
                and d.attr in DEVICE_DECORATORS:
            return True
    return False


class _Everywhere(ast.NodeTransformer):
    """The renames that hold in host and device code alike."""

    def visit_Attribute(self, node):
        self.generic_visit(node)
        if isinstance(node.value, ast.Name):
            if node.value.id == "wp" and node.attr in WP_RENAMES:
                node.attr = WP_RENAMES[node.attr]
            elif node.value.id == "np" and node.attr == "float32":
                node.attr = "float64"
        return node


class _Device(_Everywhere):
    """Inside a kernel, func or struct: literals, float constants and ``float`` become float64."""

    def __init__(self, float_globals: set[str]):
        self.float_globals = float_globals

    def visit_Constant(self, node):
        if isinstance(node.value, float):
            return ast.copy_location(_f64(node), node)
        return node

    def visit_Name(self, node):
        if isinstance(node.ctx, ast.Load):
            if node.id == "float":
                return ast.copy_location(_wp_attr("float64"), node)
            if node.id in self.float_globals:
                return ast.copy_location(_f64(node), node)
        return node


class _Module(_Everywhere):
    """Host code of one module; device definitions are handed to :class:`_Device`."""

    def __init__(self, float_globals: set[str]):
        self.device = _Device(float_globals)

    def visit_FunctionDef(self, node):
        if _is_device(node):
            local = {a.arg for a in node.args.args} | {
                n.id for n in ast.walk(node) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}
            dev = _Device(self.device.float_globals - local)
            node.args = dev.visit(node.args)
            node.returns = dev.visit(node.returns) if node.returns else None
            node.body = [dev.visit(s) for s in node.body]
            return node
        self.generic_visit(node)
        return node

    def visit_ClassDef(self, node):
        if _is_device(node):
            node.body = [self.device.visit(s) for s in node.body]
            return node
        self.generic_visit(node)
        return node

    def visit_Call(self, node):
        self.generic_visit(node)
        for kw in node.keywords:
            if kw.arg == "dtype" and isinstance(kw.value, ast.Name) and kw.value.id == "float":
                kw.value = _wp_attr("float64")
        f = node.func
        if isinstance(f, ast.Attribute) and f.attr == "HashGrid" and isinstance(f.value, ast.Name) \
                and f.value.id == "wp" and not any(kw.arg == "dtype" for kw in node.keywords):
            node.keywords.append(ast.keyword(arg="dtype", value=_wp_attr("float64")))
        return node


def float_globals(module_name: str) -> set[str]:
    """Names in a module's globals (own or imported) bound to a Python float."""
    mod = importlib.import_module(module_name)
    return {k for k, v in vars(mod).items() if type(v) is float}


def convert_source(text: str, floats: set[str]) -> str:
    """The float64 form of one module's source (see the module docstring for the rules)."""
    tree = _Module(floats).visit(ast.parse(text))
    return ast.unparse(ast.fix_missing_locations(tree)) + "\n"


def build(out_dir: Path) -> Path:
    """Write ``out_dir/warpsph``, the float64 copy of the imported package (``SRC``); returns its path."""
    src = SRC
    precision = importlib.import_module("warpsph").PRECISION
    if precision != "float32":
        raise RuntimeError(f"{src} is already a {precision} copy; build from the float32 package (leave PYTHONPATH "
                           "off the copy)")
    dst = Path(out_dir) / "warpsph"
    if dst.exists():  # replace an earlier copy, never anything else (e.g. OUT_DIR = the repository: the source)
        init = dst / "__init__.py"
        if dst.resolve() == src or not init.is_file() or "PRECISION = 'float64'" not in init.read_text():
            raise RuntimeError(f"out_dir: {dst} exists and is not an earlier float64 copy; give a folder "
                               "without a warpsph package in it (or one this script wrote)")
        shutil.rmtree(dst)
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__"))
    for path in sorted(src.rglob("*.py")):
        rel = path.relative_to(src)
        if rel.parts[0] in UNCHANGED:
            continue
        name = ".".join(("warpsph",) + rel.with_suffix("").parts).removesuffix(".__init__")
        text = convert_source(path.read_text(), float_globals(name))
        if rel == Path("__init__.py"):
            text = text.replace("PRECISION = 'float32'", "PRECISION = 'float64'")
            if "PRECISION = 'float64'" not in text:
                raise RuntimeError("warpsph/__init__.py: PRECISION = 'float32' not found; the copy would not say it is float64")
        (dst / rel).write_text(text)
    return dst


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out_dir", type=Path, help="folder to hold the float64 package (OUT_DIR/warpsph)")
    args = ap.parse_args(argv)
    print(build(args.out_dir))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
