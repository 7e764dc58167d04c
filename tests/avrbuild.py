"""Build an exported C library for an AVR (avr-gcc, avr-libc) and run it in simavr.

The firmware runs the plan for some frames at 30 Hz through behaviour switches
and input changes, counts CPU cycles per anim_step with Timer1 (no prescaler,
overflows counted), measures the stack's high-water mark by painting free RAM,
and prints one result line on the UART; simavr relays it and stops when the
firmware sleeps with interrupts off.
"""
from __future__ import annotations

import re
import shutil
import struct
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from animotion.codegen.c_export import export_c
from animotion.runtime.plan import Plan

F_CPU = 16_000_000

FIRMWARE = r"""
#include <avr/io.h>
#include <avr/interrupt.h>
#include <avr/sleep.h>
#include <stdio.h>
#include "anim.h"

#define PAINT 0xC5
extern uint8_t _end;
extern uint8_t __stack;
static volatile uint16_t overflows;
ISR(TIMER1_OVF_vect) { overflows++; }

static uint32_t cycles(void) {
    uint8_t s = SREG; cli();
    uint16_t lo = TCNT1, hi = overflows;
    if ((TIFR1 & _BV(TOV1)) && lo < 0x8000) hi++;
    SREG = s;
    return ((uint32_t)hi << 16) | lo;
}
static int put(char c, FILE *f) { (void)f; loop_until_bit_is_set(UCSR0A, UDRE0); UDR0 = c; return 0; }
static FILE out = FDEV_SETUP_STREAM(put, NULL, _FDEV_SETUP_WRITE);

__attribute__((naked, used, section(".init3"))) void paint(void) {
    uint8_t *p = &_end;
    while (p < (uint8_t *)SP - 8) *p++ = PAINT;
}

int main(void) {
    static float frame[ANIM_N_DOFS];
    UBRR0 = 0; UCSR0B = _BV(TXEN0); UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
    stdout = &out;
    TCCR1A = 0; TCCR1B = _BV(CS10); TIMSK1 = _BV(TOIE1);
    sei();
    uint32_t total = 0, worst = 0, init;
    uint32_t c0 = cycles();
    anim_init(0);
    init = cycles() - c0;
    @SCRIPT_START@
    for (uint16_t k = 0; k < @FRAMES@; k++) {
        uint32_t a = cycles();
        anim_step(k / 30.0f, frame);
        uint32_t d = cycles() - a;
        total += d; if (d > worst) worst = d;
#ifdef ANIM_PRINT_FRAMES
        putchar('f');
        for (uint8_t j = 0; j < ANIM_N_DOFS; j++) { union { float f; uint32_t u; } v = {frame[j]}; printf(" %08lx", (unsigned long)v.u); }
        putchar('\n');
#endif
        @SCRIPT_STEP@
    }
    uint8_t *p = &_end;
    while (*p == PAINT) p++;
    printf("frames %u mean %lu worst %lu init %lu stack %u x0 %ld\n", (unsigned)@FRAMES@, total / @FRAMES@, worst, init,
           (unsigned)((uint8_t *)RAMEND + 1 - p), (long)(frame[0] * 1e6f));
    loop_until_bit_is_set(UCSR0A, TXC0);
    cli(); sleep_enable(); sleep_cpu();
    return 0;
}
"""


@dataclass
class AvrResult:
    mcu: str
    flash: int  # bytes: .text + .data
    ram_static: int  # bytes: .data + .bss
    stack: int  # bytes: high-water mark of the stack (plus what the painting could not reach)
    ram_size: int
    cycles_mean: int  # per anim_step
    cycles_worst: int
    cycles_init: int
    frames: int
    values: np.ndarray | None = None  # [frames, D] what anim_step returned, with print_frames

    @property
    def cpu_at_30hz(self) -> float:
        return self.cycles_mean * 30.0 / F_CPU

    @property
    def ram(self) -> int:
        return self.ram_static + self.stack


RAM = {"atmega328p": 2048, "atmega2560": 8192}


def tools_missing() -> str | None:
    """Why the AVR build cannot run here, or None."""
    for tool in ("avr-gcc", "avr-size", "simavr"):
        if shutil.which(tool) is None:
            return f"{tool} not installed (Debian: apt-get install gcc-avr avr-libc simavr)"
    return None


def _script(plan: Plan) -> tuple[str, str]:
    """A plausible session (the same as `session`): the first behaviour selected, another
    one every 2 s, gaze moving."""
    start = "anim_select(0);"
    step = [f"if (k % 60 == 30) anim_select(1 + (k / 60) % {max(plan.n_behaviours - 1, 1)});"]
    if "gaze.x" in plan.input_names:
        step.append(f"if (k % 45 == 10) anim_set_input({plan.input_names.index('gaze.x')}, (k % 90) / 90.0f);")
    return start, " ".join(step)


def session(plan: Plan, frames: int) -> dict[int, list[tuple]]:
    """The firmware's session as commands for `cbuild.compare` (issued right after frame k)."""
    cmds: dict[int, list[tuple]] = {-1: [("select", 0, 1.0)]}
    for k in range(frames):
        if k % 60 == 30:
            cmds.setdefault(k, []).append(("select", 1 + (k // 60) % max(plan.n_behaviours - 1, 1), 1.0))
        if "gaze.x" in plan.input_names and k % 45 == 10:
            cmds.setdefault(k, []).append(("input", plan.input_names.index("gaze.x"), float(np.float32(k % 90) / np.float32(90))))
    return cmds


def build_and_run(plan: Plan, directory: Path, mcu: str = "atmega328p", frames: int = 300,
                  defines: tuple[str, ...] = (), tempo: bool = True, print_frames: bool = False) -> AvrResult:
    directory = Path(directory)
    export_c(plan, tempo=tempo).write(directory)
    if print_frames:
        defines = (*defines, "ANIM_PRINT_FRAMES")
    start, step = _script(plan)
    fw = FIRMWARE.replace("@SCRIPT_START@", start).replace("@SCRIPT_STEP@", step).replace("@FRAMES@", str(frames))
    (directory / "firmware.c").write_text(fw)
    elf = directory / f"firmware-{mcu}.elf"
    cmd = ["avr-gcc", f"-mmcu={mcu}", f"-DF_CPU={F_CPU}UL", "-std=gnu99", "-Os", "-Wall", "-Wextra", "-Werror",
           "-ffunction-sections", "-fdata-sections", "-Wl,--gc-sections", *(f"-D{d}" for d in defines),
           "-o", str(elf), str(directory / "firmware.c"), str(directory / "anim.c"), "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode:
        raise RuntimeError(f"the generated C does not compile:\n{res.stderr[-4000:]}")
    sizes = subprocess.run(["avr-size", "-A", str(elf)], check=True, capture_output=True, text=True).stdout
    sec = {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\.\w+)\s+(\d+)", sizes, re.M)}
    run = subprocess.run(["simavr", "-m", mcu, "-f", str(F_CPU), str(elf)], capture_output=True, text=True, timeout=300)
    text = run.stdout + run.stderr
    m = re.search(r"frames (\d+) mean (\d+) worst (\d+) init (\d+) stack (\d+)", text)
    if m is None:
        raise RuntimeError(f"no result from simavr:\n{text[-2000:]}")
    values = None
    if print_frames:
        # simavr relays each UART line coloured and ending in '.': keep the hex words
        rows = [m.split() for m in re.findall(r"f((?: [0-9a-f]{8})+)", text)]
        values = np.array([[struct.unpack("<f", struct.pack("<I", int(h, 16)))[0] for h in row] for row in rows])
    return AvrResult(mcu, sec.get(".text", 0) + sec.get(".data", 0), sec.get(".data", 0) + sec.get(".bss", 0),
                     int(m.group(5)), RAM[mcu], int(m.group(2)), int(m.group(3)), int(m.group(4)), int(m.group(1)), values)
