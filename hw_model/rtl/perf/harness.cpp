// Timing and speed harness of one reference RTL unit under Verilator (--cc --exe).
//
//   harness STIM MODE SECONDS SEED [+PLUSARG ...]
//
// STIM: little-endian 32-bit words, RECORD_WORDS per input transaction (perf_ports.h,
// written by measure.py, says how a record maps to the unit's in_* ports); the records
// are offered in order and again from the start when they run out. MODE `full` holds
// in_valid and out_ready high; `gaps` raises in_valid with chance 0.8 and out_ready with
// chance 0.7 each cycle (seeded), as the cocotb benches do by default. Runs until
// SECONDS of this process's CPU time have passed and prints one JSON object:
//   latency: cycles from an input handshake (the clock edge where in_valid and in_ready
//            are high) to that transaction's output handshake (out_valid and out_ready),
//   interval: cycles between consecutive input handshakes (the first 16 left out),
//   cycles, transactions (output handshakes), cpu_s: the simulated cycles and results
//            and the CPU time they took (two eval() a cycle, no tracing).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <vector>

#include "perf_ports.h"
#include "verilated.h"

namespace {

double cpu_seconds() {
    timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

// xorshift64*: the gaps' random stream (same seed, same run).
struct Rng {
    uint64_t s;
    explicit Rng(uint64_t seed) : s(seed * 0x9e3779b97f4a7c15ULL + 1) {}
    double next() {
        s ^= s >> 12;
        s ^= s << 25;
        s ^= s >> 27;
        return ((s * 0x2545f4914f6cdd1dULL) >> 11) * (1.0 / 9007199254740992.0);
    }
};

// min / mean / max of a count of cycles.
struct Stat {
    uint64_t n = 0, sum = 0, lo = UINT64_MAX, hi = 0;
    void add(uint64_t v) {
        ++n;
        sum += v;
        if (v < lo) lo = v;
        if (v > hi) hi = v;
    }
    void print(const char* name) const {
        if (n == 0) {
            std::printf("\"%s\": null", name);
            return;
        }
        std::printf("\"%s\": {\"min\": %llu, \"mean\": %.4f, \"max\": %llu, \"n\": %llu}", name,
                    (unsigned long long)lo, double(sum) / double(n), (unsigned long long)hi,
                    (unsigned long long)n);
    }
};

}  // namespace

int main(int argc, char** argv) {
    if (argc < 5) {
        std::fprintf(stderr, "usage: %s STIM full|gaps SECONDS SEED [+PLUSARG ...]\n", argv[0]);
        return 2;
    }
    std::vector<uint32_t> words;
    if (FILE* f = std::fopen(argv[1], "rb")) {
        uint32_t buf[4096];
        size_t got;
        while ((got = std::fread(buf, 4, 4096, f)) > 0) words.insert(words.end(), buf, buf + got);
        std::fclose(f);
    } else {
        std::fprintf(stderr, "%s: cannot read\n", argv[1]);
        return 2;
    }
    const size_t records = words.size() / RECORD_WORDS;
    if (records == 0) {
        std::fprintf(stderr, "%s: no complete record of %d words\n", argv[1], RECORD_WORDS);
        return 2;
    }
    const bool gaps = std::string(argv[2]) == "gaps";
    const double seconds = std::atof(argv[3]);
    Rng rng(std::strtoull(argv[4], nullptr, 10));
    const double p_valid = gaps ? 0.8 : 1.0, p_ready = gaps ? 0.7 : 1.0;

    Verilated::commandArgs(argc, argv);  // +TABLE_FILE= and the like
    TOP* t = new TOP;
    auto tick = [&]() {
        t->clk = 0;
        t->eval();
        t->clk = 1;
        t->eval();
    };
    t->rst = 1;
    t->in_valid = 0;
    t->out_ready = 0;
    for (int k = 0; k < 3; ++k) tick();
    t->rst = 0;

    // Input handshake cycles of the transactions in flight, oldest first (a ring).
    std::vector<uint64_t> ring(1 << 16);
    size_t head = 0, tail = 0;
    Stat latency, interval;
    uint64_t cycle = 0, last_in = 0, accepted = 0, done = 0;
    size_t next = 0;
    bool offering = false;
    auto offer = [&]() {
        if (rng.next() < p_valid) {
            drive(t, &words[next * RECORD_WORDS]);
            next = (next + 1) % records;
            t->in_valid = 1;
            offering = true;
        } else {
            t->in_valid = 0;
            offering = false;
        }
    };
    offer();
    t->out_ready = rng.next() < p_ready;
    const double t0 = cpu_seconds();
    double elapsed = 0.0;
    for (;;) {
        t->clk = 0;
        t->eval();
        const bool take_in = offering && t->in_ready;
        const bool take_out = t->out_valid && t->out_ready;
        t->clk = 1;
        t->eval();
        ++cycle;
        if (take_in) {
            if (accepted >= 16) interval.add(cycle - last_in);
            last_in = cycle;
            ++accepted;
            ring[head] = cycle;
            head = (head + 1) & (ring.size() - 1);
        }
        if (take_out) {
            if (tail == head) {
                std::fprintf(stderr, "cycle %llu: a result with no input in flight\n",
                             (unsigned long long)cycle);
                return 1;
            }
            latency.add(cycle - ring[tail]);
            tail = (tail + 1) & (ring.size() - 1);
            ++done;
        }
        if (!offering || take_in) offer();
        t->out_ready = rng.next() < p_ready;
        if ((cycle & 1023) == 0) {
            elapsed = cpu_seconds() - t0;
            if (elapsed >= seconds) break;
            if (cycle > (1ULL << 20) && done == 0) {
                std::fprintf(stderr, "no result in %llu cycles\n", (unsigned long long)cycle);
                return 1;
            }
        }
    }
    t->final();
    std::printf("{\"mode\": \"%s\", \"cycles\": %llu, \"transactions\": %llu, \"accepted\": "
                "%llu, \"cpu_s\": %.6f, ",
                gaps ? "gaps" : "full", (unsigned long long)cycle, (unsigned long long)done,
                (unsigned long long)accepted, elapsed);
    latency.print("latency");
    std::printf(", ");
    interval.print("interval");
    std::printf("}\n");
    delete t;
    return 0;
}
