"""`python -m lf_torchrl.cli <tool> [args]`: an `lf-*` command without its console script (train, evaluate, ...)."""

import sys

from lf_torchrl.cli.commands import TOOLS, run_tool

tool = f"lf-{sys.argv[1]}" if len(sys.argv) > 1 else ""
if tool not in TOOLS:
    print(f"usage: python -m lf_torchrl.cli {{{','.join(t[3:] for t in TOOLS)}}} [args]", file=sys.stderr)
    raise SystemExit(2)
sys.argv = [tool, *sys.argv[2:]]
run_tool(tool)
