"""Where a render's time goes inside llvmpipe's generated code: perf samples against the JIT's
own instructions, disassembled from the running process.

    python tools/profile_jit.py                                  # default scene, fs-product, 512x384
    python tools/profile_jit.py --scene assets/scenes/glossy.toml --sampler mis --seconds 8

(fsgl must be importable: installed by tools/setup.sh, or PYTHONPATH=. from the checkout.
Needs `perf` and `gdb` on the PATH, and permission to attach to a child process:
apt-get install linux-perf gdb; kernel.perf_event_paranoid <= 1 or root.)

A child process renders the scene in a loop (--aa 1, exact visibility); `perf record -p`
samples it for --seconds, then gdb disassembles the code around the samples that fell in
anonymous (JIT) memory. llvmpipe emits a texel fetch as a call into a small function per
texture, so the code splits into functions at each `ret`: the table prints the shares of
all samples in the shader's main body and in each called function, with the texture slot
it reads (the offset of its descriptor in the JIT context, ``(%rdi)``) and whether it
gathers (`vpgatherdd`: a one-channel texture) or loads lane by lane (an RGBA one), then
the hottest instructions of the main body. docs/guide/benchmarks.md ("What llvmpipe's code
spends a step on") reads such a profile.
"""

from __future__ import annotations

import argparse
import collections
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SCENE = ROOT / "assets" / "scenes" / "default.toml"
WINDOW = 0x10000  # bytes of code disassembled below and above the hottest JIT address

RENDER_LOOP = """
import sys
from pathlib import Path
from fsgl.renderer import Renderer
from fsgl.scene import load_scene
scene = load_scene(Path(sys.argv[1])).with_overrides(width=int(sys.argv[3]), height=int(sys.argv[4]))
renderer = Renderer(scene)
renderer.gbuffer_cache.max_bytes = 0
renderer.render(sys.argv[2], 32, seed=0, aa=1)
print("ready", flush=True)
seed = 1
while True:
    renderer.render(sys.argv[2], 32, seed=seed, aa=1)
    seed += 1
"""


@dataclass
class Function:
    start: int
    instructions: list[tuple[int, str]]

    @property
    def end(self) -> int:
        return self.instructions[-1][0] + 1

    def descriptor(self) -> str:
        """The first ``0x..(%rdi)`` operand: where the function reads its texture's descriptor."""
        for _, text in self.instructions:
            found = re.search(r"(0x[0-9a-f]+)\(%rdi\)", text)
            if found:
                return found.group(1)
        return "-"

    def kind(self) -> str:
        texts = [text for _, text in self.instructions]
        if any("gather" in t for t in texts):
            return "gather"
        if sum("vinserti128" in t or "vmovdqa (" in t for t in texts) >= 4:
            return "lane loads"
        return ""


def run(command: list[str], **options) -> subprocess.CompletedProcess:
    return subprocess.run(command, capture_output=True, text=True, check=False, **options)


def samples_by_address(data: Path) -> collections.Counter:
    script = run(["perf", "script", "-i", str(data), "-F", "ip,dso"])
    counts: collections.Counter = collections.Counter()
    for line in script.stdout.splitlines():
        parts = line.split(maxsplit=1)
        if len(parts) < 2:
            continue
        # perf names anonymous executable memory after the process's perf map (or [JIT], [unknown])
        jit = re.search(r"perf-\d+\.map|\[JIT\]|\[unknown\]", parts[1]) is not None
        counts[int(parts[0], 16) if jit else -1] += 1  # -1: the driver, Python, the kernel
    return counts


def disassemble(pid: int, start: int, end: int) -> list[tuple[int, str]]:
    count = (end - start) // 3  # at least every instruction of the range (the shortest are 1-3 bytes)
    out = run(["gdb", "-p", str(pid), "-batch", "-ex", f"x/{count}i {start:#x}"])
    instructions = []
    for line in out.stdout.splitlines():
        found = re.match(r"\s*(?:=>)?\s*0x([0-9a-f]+)(?: <[^>]*>)?:\s+(.*)", line)
        if found:
            address = int(found.group(1), 16)
            if address >= end:
                break
            instructions.append((address, found.group(2)))
    return instructions


def functions_of(instructions: list[tuple[int, str]]) -> list[Function]:
    """The code split after each `ret` (padding between functions dropped)."""
    functions: list[Function] = []
    current: list[tuple[int, str]] = []
    for address, text in instructions:
        if not current and text.startswith(("nop", "data16", "cs nop", "int3", "add    %al,(%rax)", "xchg")):
            continue
        current.append((address, text))
        if text.startswith("ret"):
            functions.append(Function(current[0][0], current))
            current = []
    if current:
        functions.append(Function(current[0][0], current))
    return functions


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scene", type=Path, default=DEFAULT_SCENE)
    parser.add_argument("--sampler", default="fs-product")
    parser.add_argument("--size", default="512x384", help="WxH")
    parser.add_argument("--seconds", type=float, default=6.0, help="how long perf samples")
    parser.add_argument("--top", type=int, default=25, help="hottest main-body instructions printed")
    args = parser.parse_args()
    for tool in ("perf", "gdb"):
        if shutil.which(tool) is None:
            sys.exit(f"profile_jit: needs {tool} on the PATH (apt-get install linux-perf gdb)")
    width, height = (int(v) for v in args.size.lower().split("x"))
    errors = tempfile.TemporaryFile("w+")  # the child's warnings and errors (a pipe could fill up)
    child = subprocess.Popen([sys.executable, "-c", RENDER_LOOP, str(args.scene), args.sampler, str(width),
                              str(height)], stdout=subprocess.PIPE, stderr=errors, text=True)
    try:
        if child.stdout is None or child.stdout.readline().strip() != "ready":
            child.wait()
            errors.seek(0)
            last = (errors.read().strip().splitlines() or ["no output"])[-1]
            sys.exit(f"profile_jit: the render loop did not start: {last}")
        time.sleep(1.0)
        with tempfile.TemporaryDirectory() as folder:
            data = Path(folder) / "perf.data"
            record = run(["perf", "record", "-p", str(child.pid), "-o", str(data), "--", "sleep", str(args.seconds)])
            if not data.exists():
                sys.exit(f"profile_jit: perf record failed: {record.stderr.strip().splitlines()[-1:]}")
            counts = samples_by_address(data)
        total = sum(counts.values())
        jit = {address: n for address, n in counts.items() if address >= 0}
        if not jit:
            sys.exit("profile_jit: no samples fell in JIT code (is the driver llvmpipe?)")
        hottest = max(jit, key=jit.get)
        near = {address: n for address, n in jit.items() if abs(address - hottest) < WINDOW}
        functions = functions_of(disassemble(child.pid, min(near), max(near) + 64))
    finally:
        child.kill()
        child.wait()

    def share(function: Function) -> int:
        return sum(n for address, n in near.items() if function.start <= address < function.end)

    print(f"{args.scene.name} {width}x{height} {args.sampler}: {total} samples, "
          f"{100 * sum(jit.values()) / total:.1f}% in JIT code, {100 * sum(near.values()) / total:.1f}% "
          f"in the {len(functions)} functions disassembled")
    print(f"{'share':>7} {'start':>14} {'instr':>6}  {'descriptor':>10}  kind")
    main_body = max(functions, key=lambda f: len(f.instructions))
    for function in sorted(functions, key=share, reverse=True):
        part = share(function)
        if part < total * 0.002:
            break
        name = "main body" if function is main_body else function.kind()
        print(f"{100 * part / total:6.2f}% {function.start:#14x} {len(function.instructions):6d}  "
              f"{function.descriptor():>10}  {name}")
    print(f"\nhottest instructions of the main body ({main_body.start:#x}):")
    hot = sorted(((near.get(address, 0), address, text) for address, text in main_body.instructions), reverse=True)
    for n, address, text in hot[:args.top]:
        print(f"{100 * n / total:6.2f}% {address - main_body.start:#07x}  {text}")


if __name__ == "__main__":
    main()
