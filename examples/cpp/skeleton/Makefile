# Build the submission: `make` must produce bin/solution (the protocol's executable).
CXX      ?= g++
# -O1: these programs run for milliseconds; -O2 compiles ~40 % longer for no measurable gain.
CXXFLAGS ?= -std=c++17 -O1 -Wall -Wextra

bin/solution: main.cpp json.hpp
	mkdir -p bin
	$(CXX) $(CXXFLAGS) -o $@ main.cpp

clean:
	rm -rf bin

.PHONY: clean
