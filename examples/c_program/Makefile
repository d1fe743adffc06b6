# Builds main.c against the generated solver of the Staubli TX60.
#   make                      # uses the checked-in generated/staubli_tx60
#   make GEN=out/my_arm       # another generated directory (rename the symbols in main.c)
#   make BUILD=/tmp/b         # where the objects and the program go
# The flags are the project's strict ones: the generated C compiles without a warning.
GEN ?= ../../generated/staubli_tx60
BUILD ?= .
CC ?= cc
CFLAGS ?= -std=c99 -Wall -Wextra -Werror -O2

$(BUILD)/tx60_ik: main.c $(GEN)/staubli_tx60.c $(GEN)/staubli_tx60.h
	$(CC) $(CFLAGS) -I$(GEN) -o $@ main.c $(GEN)/staubli_tx60.c -lm

clean:
	rm -f $(BUILD)/tx60_ik

.PHONY: clean
