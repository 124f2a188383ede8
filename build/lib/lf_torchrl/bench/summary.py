"""The figures of an `lf-bench` result as a short table for the terminal (the JSON on stdout stays whole), and what
they say about precision on this machine: bf16 pays only where the CPU multiplies bf16 natively, and there only
inside a population."""

from __future__ import annotations


def summary(result: dict) -> str:
    """A few lines for a person: the machine, one row a case, and the precision these figures advise."""
    lines = [header(result)]
    lines += env_rows(result) if result["benchmark"] == "env" else train_rows(result)
    if "beside_busy" in result:
        lines.append(beside_busy_row(result["beside_busy"]))
    if result["benchmark"] != "env":
        lines.append(precision_advice(result))
    return "\n".join(lines)


def header(result: dict) -> str:
    m, code = result.get("machine", {}), result.get("code", {})
    where = m.get("cuda") or m.get("cpu_model") or m.get("processor")
    if not m.get("cuda") and m.get("matmul"):
        where += f" ({m['matmul']})"
    threads = m.get("torch_threads")
    commit = (code.get("commit") or "?")[:7] + (" dirty" if code.get("dirty") else "")
    return f"{where}, {threads} thread{'s' if threads != 1 else ''}, torch {m.get('torch')}, commit {commit}"


def table(head: list[str], rows: list[list[str]]) -> list[str]:
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    return ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in [head, *rows]]


# (header, key, format) of a case's row: the on-policy benchmark times an update, the off-policy one a round
ON_POLICY = [
    ("update s", "update_s", "{:.3f}"),
    ("frames/s", "loop_frames_per_s", "{:,.0f}"),
    ("a seed vs 1 fp32", "per_seed_speedup_vs_1_fp32", "{:.2f}x"),
    ("share of bmm rate", "fraction_of_bmm_rate", "{:.2f}"),
    ("projected run s a seed", "projected_run_s_per_seed", "{:,.0f}"),
]
OFF_POLICY = [
    ("ms a round", "round_ms", "{:.1f}"),
    ("ms a seed", "round_ms_per_seed", "{:.1f}"),
    ("a seed vs 1 fp32", "per_seed_speedup_vs_1_fp32", "{:.2f}x"),
    ("share of bmm rate", "fraction_of_bmm_rate", "{:.2f}"),
    ("paper run s a seed", "projected_paper_run_s_per_seed", "{:,.0f}"),
    ("grid h", "projected_grid_h", "{:.2f}"),
]


def train_rows(result: dict) -> list[str]:
    cases = result["cases"]
    columns = ON_POLICY if "update_s" in next(iter(cases.values())) else OFF_POLICY
    rows = [[name, *(fmt.format(c[key]) for _, key, fmt in columns)] for name, c in cases.items()]
    return table(["case", *(head for head, _, _ in columns)], rows)


def beside_busy_row(busy: dict) -> str:
    """Time beside one busy process over time alone, a case (a round) or a game count (the env)."""
    ratios = ", ".join(f"{name} {c['beside_over_alone']:.2f}x" for name, c in busy.items() if name != "threads")
    threads = busy["threads"] if isinstance(busy["threads"], int) else "the free cores"
    return f"beside one busy process (time beside / alone; threads: {threads}): {ratios}"


def precision_advice(result: dict) -> str:
    """bf16 against fp32 at the same population size, a seed's time each, and what the CPU does with bf16."""
    cases = result["cases"]
    bf16 = next((c for c in cases.values() if c["precision"] == "bf16"), None)
    fp32 = next((c for c in cases.values() if c["precision"] == "fp32" and bf16 and c["seeds"] == bf16["seeds"]), None)
    if bf16 is None or fp32 is None:
        return "precision: no bf16 case beside an fp32 one of the same seeds in this run"
    gain = bf16["per_seed_speedup_vs_1_fp32"] / fp32["per_seed_speedup_vs_1_fp32"]
    m = result.get("machine", {})
    native = m.get("cuda") or m.get("native_bf16")
    how = f"native bf16: {native}" if native else "bf16 emulated on this CPU"
    S = bf16["seeds"]
    if gain > 1:
        verdict = (
            f"{S} bf16 seeds train {gain:.2f}x faster a seed than {S} fp32 seeds ({how}): algo.precision=bf16 pays here"
        )
    else:
        verdict = f"{S} bf16 seeds train {1 / gain:.2f}x slower a seed than {S} fp32 seeds ({how}): train in fp32 here"
    return f"precision: {verdict}"


def env_rows(result: dict) -> list[str]:
    steps, compiled = result["env_steps_per_s"], result.get("compiled_env_steps_per_s", {})
    head = ["games", "env-steps/s", *(["compiled"] if compiled else [])]
    rows = [[n, f"{v:,.0f}", *([f"{compiled[n]:,.0f}"] if compiled else [])] for n, v in steps.items()]
    lines = table(head, rows)
    if "ratio_vs_mpe2" in result:
        lines.append(
            f"mpe2's simple_tag_v3: {result['mpe2_env_steps_per_s']:,.0f} env-steps/s; "
            f"{result['ratio_vs_mpe2']:,.0f}x that at {result['ratio_at_num_envs']} games"
        )
    return lines
