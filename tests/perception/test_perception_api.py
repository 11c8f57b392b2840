import ast
import pathlib
import subprocess
import sys

import perception
import perception.synthetic


def test_all_names_importable_and_sorted():
    for mod in (perception, perception.synthetic):
        assert mod.__all__ == sorted(mod.__all__)
        for name in mod.__all__:
            assert getattr(mod, name) is not None


def test_perception_never_imports_harvest_plan():
    root = pathlib.Path(perception.__file__).parent
    for path in root.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            else:
                continue
            assert not any(n.split(".")[0] == "harvest_plan" for n in names), path
    code = "import sys, perception, perception.train; print('harvest_plan' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
