// Verilator harness of the pipeline top (pipeline_top.v):
//
//   Vpipeline_top TRACE_DIR OUT_DIR [MAX_CYCLES]
//
// Loads the work images of TRACE_DIR (`convpipe simulate --trace`; the RTL reads them
// by $readmemh through +trace=TRACE_DIR), clocks until the frame is over, and writes
// OUT_DIR/rtl_events.hex (events.hex's format: cycle kind part item arg, each cycle's
// events in the model's part order) and OUT_DIR/rtl_summary.json (cycles, per unit
// busy / stalled / starved, per link the largest and mean occupancy, as report.json
// defines them, per real unit its results checked against the bit-accurate model's and
// those that differed, and the CPU seconds of the simulation loop). A frame that does not end
// within MAX_CYCLES (default 2^32) is a deadlock: a message and exit status 1.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string>
#include <unordered_map>
#include <vector>

#include "Vpipeline_top.h"
#include "svdpi.h"
#include "verilated.h"

namespace {

struct Event {
    uint64_t cycle;
    uint32_t kind, part;
    uint64_t item;
    uint32_t arg, key;
    uint64_t seq;
};

std::vector<Event> events;

// A real unit's results against the bit-accurate model's (pl_check), per unit, and its
// timing: cycles from an operation's take to its result (latency) and between two takes
// of one lane (interval), the least and the most.
struct Check {
    uint64_t checked = 0, mismatched = 0;
    long long first = -1;
    uint64_t lat_min = UINT64_MAX, lat_max = 0, lat_sum = 0, timed = 0;
    uint64_t iv_min = UINT64_MAX;
    std::unordered_map<long long, uint64_t> taken;   // operation -> cycle
    std::unordered_map<int, uint64_t> last_take;     // lane -> cycle
};
Check checks[5];
// The cycle being simulated (the DPI calls come from its rising edge).
uint64_t now_cycle = 0;

double cpu_seconds() {
    timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

// HAS_PMU from params.f: without the unit the link after the transformer is ct_to_et.
bool has_pmu(const std::string& dir) {
    std::ifstream f(dir + "/params.f");
    std::string line;
    while (std::getline(f, line))
        if (line.rfind("-GHAS_PMU=", 0) == 0) return line.substr(10) != "0";
    return true;
}

}  // namespace

extern "C" void pl_event(long long cycle, int kind, int part, long long item, int arg,
                         int key) {
    events.push_back({(uint64_t)cycle, (uint32_t)kind, (uint32_t)part, (uint64_t)item,
                      (uint32_t)arg, (uint32_t)key, events.size()});
}

extern "C" void pl_check(int unit, long long op, int ok) {
    if (unit < 0 || unit >= 5) return;
    Check& c = checks[unit];
    ++c.checked;
    if (!ok) {
        if (c.mismatched == 0) c.first = op;
        ++c.mismatched;
    }
    auto t = c.taken.find(op);
    if (t != c.taken.end()) {
        uint64_t lat = now_cycle - t->second;
        c.lat_min = std::min(c.lat_min, lat);
        c.lat_max = std::max(c.lat_max, lat);
        c.lat_sum += lat;
        ++c.timed;
        c.taken.erase(t);
    }
}

extern "C" void pl_take(int unit, int lane, long long op) {
    if (unit < 0 || unit >= 5) return;
    Check& c = checks[unit];
    c.taken[op] = now_cycle;
    auto l = c.last_take.find(lane);
    if (l != c.last_take.end()) c.iv_min = std::min(c.iv_min, now_cycle - l->second);
    c.last_take[lane] = now_cycle;
}

int main(int argc, char** argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: %s TRACE_DIR OUT_DIR [MAX_CYCLES]\n", argv[0]);
        return 2;
    }
    std::string trace = argv[1], out = argv[2];
    uint64_t cap = argc > 3 ? std::strtoull(argv[3], nullptr, 10) : (1ULL << 32);
    std::string plus = "+trace=" + trace;
    const char* vargs[] = {argv[0], plus.c_str()};
    auto ctx = new VerilatedContext;
    ctx->commandArgs(2, vargs);
    auto top = new Vpipeline_top{ctx};

    top->clk = 0;
    top->rst = 1;
    top->eval();
    top->clk = 1;
    top->eval();
    top->clk = 0;
    top->rst = 0;
    top->eval();
    events.clear();
    double t0 = cpu_seconds();
    bool deadlock = false;
    while (!top->finished) {
        if (top->cycle >= cap) {
            deadlock = true;
            break;
        }
        now_cycle = top->cycle;
        top->clk = 1;
        top->eval();
        top->clk = 0;
        top->eval();
    }
    double sim_s = cpu_seconds() - t0;
    uint64_t cycles = top->cycle;

    std::stable_sort(events.begin(), events.end(), [](const Event& a, const Event& b) {
        if (a.cycle != b.cycle) return a.cycle < b.cycle;
        return a.key < b.key;
    });
    std::string ev;
    ev.reserve(events.size() * 43);
    char buf[64];
    for (const Event& e : events) {
        std::snprintf(buf, sizeof buf, "%016llx%02x%04x%012llx%08x\n",
                      (unsigned long long)e.cycle, e.kind & 0xff, e.part & 0xffff,
                      (unsigned long long)(e.item & 0xffffffffffffULL), e.arg);
        ev += buf;
    }
    {
        std::ofstream f(out + "/rtl_events.hex");
        if (!f) {
            std::fprintf(stderr, "Vpipeline_top: %s: cannot write\n", out.c_str());
            return 2;
        }
        f << ev;
    }
    auto word = [&](const uint32_t* w, int idx64) {
        return (uint64_t)w[2 * idx64] | ((uint64_t)w[2 * idx64 + 1] << 32);
    };
    const char* units[5] = {"coefficient_transformer", "perturbation_max", "envelope_tester",
                            "binary_depth", "root_solver"};
    bool pmu = has_pmu(trace);
    const char* links[6] = {"ctx_to_ct", pmu ? "ct_to_pmu" : "ct_to_et", "pmu_to_et",
                            "et_to_bdu", "bdu_to_rs", "rs_to_fb"};
    std::ostringstream js;
    js << "{\n  \"cycles\": " << cycles << ",\n  \"units\": {";
    bool first = true;
    for (int u = 0; u < 5; ++u) {
        if (u == 1 && !pmu) continue;
        js << (first ? "\n" : ",\n") << "    \"" << units[u] << "\": {\"busy\": "
           << word(top->unit_counts.data(), 3 * u) << ", \"stalled\": "
           << word(top->unit_counts.data(), 3 * u + 1) << ", \"starved\": "
           << word(top->unit_counts.data(), 3 * u + 2) << "}";
        first = false;
    }
    js << "\n  },\n  \"fifos\": {";
    first = true;
    for (int l = 0; l < 6; ++l) {
        if (l == 2 && !pmu) continue;
        uint64_t mx = top->fifo_max.data()[l];
        uint64_t sum = word(top->fifo_sum.data(), l);
        char mean[64];
        std::snprintf(mean, sizeof mean, "%.17g", cycles ? (double)sum / cycles : 0.0);
        js << (first ? "\n" : ",\n") << "    \"" << links[l] << "\": {\"max\": " << mx
           << ", \"mean\": " << mean << "}";
        first = false;
    }
    char secs[64];
    std::snprintf(secs, sizeof secs, "%.6f", sim_s);
    js << "\n  },\n  \"checks\": {";
    first = true;
    for (int u = 0; u < 5; ++u) {
        const Check& c = checks[u];
        if (c.checked == 0) continue;
        js << (first ? "\n" : ",\n") << "    \"" << units[u] << "\": {\"checked\": " << c.checked
           << ", \"mismatched\": " << c.mismatched << ", \"first_mismatch\": " << c.first
           << ", \"latency_min\": " << (c.timed ? c.lat_min : 0)
           << ", \"latency_max\": " << c.lat_max
           << ", \"latency_mean\": " << (c.timed ? (double)c.lat_sum / c.timed : 0.0)
           << ", \"interval_min\": " << (c.iv_min == UINT64_MAX ? 0 : c.iv_min) << "}";
        first = false;
    }
    js << "\n  },\n  \"sim_seconds\": " << secs << "\n}\n";
    std::ofstream(out + "/rtl_summary.json") << js.str();
    if (deadlock) {
        // The events so far are written, to find where it stopped.
        std::fprintf(stderr, "Vpipeline_top: the frame did not end in %llu cycles (deadlock)\n",
                     (unsigned long long)cap);
        return 1;
    }
    top->final();
    delete top;
    delete ctx;
    return 0;
}
