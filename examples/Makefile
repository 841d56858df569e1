# SPDX-License-Identifier: MIT
# The examples, built against an installed libhavtune only (pkg-config havtune).
CFLAGS ?= -O2 -g -Wall -Wextra
HAVTUNE_CFLAGS := $(shell pkg-config --cflags havtune)
HAVTUNE_LIBS   := $(shell pkg-config --libs havtune)

all: producer subscriber
producer: producer.c
	$(CC) $(CFLAGS) $(HAVTUNE_CFLAGS) $< $(HAVTUNE_LIBS) -lm -o $@
subscriber: subscriber.c
	$(CC) $(CFLAGS) $(HAVTUNE_CFLAGS) $< $(HAVTUNE_LIBS) -o $@
clean:
	rm -f producer subscriber
.PHONY: all clean
