"""Function symbols of an Arm ELF image, for the profilers in this folder."""
import subprocess


def function_symbols(image):
    """[(start, size, name)] of the image's functions, by start (the Thumb bit cleared)."""
    syms = []
    out = subprocess.run(["arm-none-eabi-nm", "-C", "-S", "--defined-only", image],
                         capture_output=True, text=True, check=True).stdout
    for line in out.splitlines():
        parts = line.split(" ", 3)
        if len(parts) == 4 and parts[2] in "tTwW":
            syms.append((int(parts[0], 16) & ~1, int(parts[1], 16), parts[3]))
    syms.sort()
    return syms
