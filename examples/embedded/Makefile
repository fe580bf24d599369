# Build the firmware-style loop around an exported controller:
#     make -C examples/embedded EXPORT=/path/to/export/folder
# (the folder `antislip export --format c --out ...` wrote; an absolute path, or one relative
# to examples/embedded, since make -C runs here). The flags keep the step's bits
# those of antislip's compiled kernel: no fused multiply-adds, no fast-math.
CC ?= cc
EXPORT ?= export
OUT ?= antislip_loop
NAME ?= antislip_ctrl
CFLAGS = -std=c99 -O2 -fno-fast-math -ffp-contract=off -Wall -Wextra -pedantic

$(OUT): main.c $(EXPORT)/$(NAME).c $(EXPORT)/$(NAME).h
	$(CC) $(CFLAGS) -I $(EXPORT) -o $@ main.c $(EXPORT)/$(NAME).c -lm

.PHONY: clean
clean:
	rm -f $(OUT)
