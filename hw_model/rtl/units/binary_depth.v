// Binary-depth unit (src/units/binary_depth.rs): one shell's depth search in one pixel's
// column, both ends: the first leaf cell not culled front to back (near child first) and
// the last back to front, to `levels` halvings of the depth range.
//
// A depth cell is culled by its range (it holds no leaf of leaf_lo..leaf_hi: no step, no
// test) or by the envelope test of its coefficients (depth_step.v, then with
// perturbations the perturbation max unit's R and live mask of the cell, then
// envelope_tester_dp.v); a cell's children are searched with the mask its own bound left.
// With `within` (depth coherence) the search starts at the deepest cell holding all of
// leaf_lo..leaf_hi, reached from the column's root by steps without tests
// (`Query::interval_within`); without it, at the root (`Query::interval`). RENORM
// applies block floating point (renormalize.v) after every step.
//
// A sequential FSM with a stack: per level the cell's coefficients, its live mask and
// how many of its children were tried. Buses as in perturbation_max.v.
//
// Handshake (lib/pipe_shell.v's rules): in_ready while idle; the result is held on out_*
// with out_valid until out_ready. Latency in cycles from the input beat to out_valid:
// 2 + (start level, with `within`) + for each search (front, then back if the front one
// found a leaf): 1 per child tried (a range cull ends there) + 1 per envelope test
// (+ 2*nodes + 1 for the perturbation max unit when nodes > 1) + 1 per return to a
// parent (54 to 195 cycles a search on the bundled scenes at 24x16, docs/test-vectors.md).
`timescale 1ns / 1ps
module binary_depth #(
    parameter W         = 48,  // coefficient format
    parameter FRAC      = 40,
    parameter SIGNED    = 1,
    parameter ROUND     = 0,
    parameter OVERFLOW  = 1,
    parameter PW        = 48,  // perturbation format (the bound R)
    parameter PFRAC     = 24,
    parameter PSIGNED   = 1,
    parameter PROUND    = 0,
    parameter POVERFLOW = 1,
    parameter NMAX      = 1,   // most nodes of a tree
    parameter NB        = 1,   // node-count bits
    parameter PB        = 6,   // parent-index bits
    parameter LEVELS    = 12,  // most depth levels (leaf-index bits)
    parameter LB        = 8,   // bits of the levels input
    parameter RENORM    = 0    // 1: block floating point after every step
) (
    input  wire                 clk,
    input  wire                 rst,
    input  wire                 in_valid,
    output wire                 in_ready,
    input  wire                 in_within,   // restricted search (depth coherence)
    input  wire                 in_tight,
    /* verilator lint_off UNUSEDSIGNAL */
    input  wire [LB-1:0]        in_levels,   // depth levels of this search (<= LEVELS)
    /* verilator lint_on UNUSEDSIGNAL */
    input  wire [LEVELS-1:0]    in_leaf_lo,  // leaf cells searched, inclusive
    input  wire [LEVELS-1:0]    in_leaf_hi,
    input  wire [NB-1:0]        in_nodes,
    input  wire [NMAX-1:0]      in_mask,
    input  wire [NMAX*PB-1:0]   in_parents,
    input  wire [NMAX*10*W-1:0] in_coefs,    // the column's root (the pixel's tile)
    output wire                 out_valid,
    input  wire                 out_ready,
    output reg                  out_found,
    output reg  [LEVELS-1:0]    out_first,
    output reg  [LEVELS-1:0]    out_last
);
    // Yosys's chparam gives the format parameters as unsigned values; as integers the
    // conversions' shifts (IFRAC - FRAC, negative when bits are appended) stay signed.
    localparam integer FRAC_I = FRAC, PFRAC_I = PFRAC;
    localparam CW = LEVELS + 1;                 // cell index at any level, and a spare bit
    localparam VB = $clog2(LEVELS + 2);         // level bits
    localparam NW = NMAX * 10 * W;
    localparam [2:0] IDLE = 3'd0, START = 3'd1, DESCEND = 3'd2, CHOOSE = 3'd3,
                     PMU_IN = 3'd4, PMU_OUT = 3'd5, TEST = 3'd6, DONE = 3'd7;

    reg [2:0]          state;
    reg                narrow, tight, front;
    reg [VB-1:0]       levels, lvl, start;
    reg [CW-1:0]       lo, hi, cur, scell, cand;
    reg [LEVELS-1:0]   first;
    reg [NB-1:0]       nodes;
    /* verilator lint_off UNUSEDSIGNAL */
    reg [NMAX*PB-1:0]  parents;                 // unused without perturbations
    /* verilator lint_on UNUSEDSIGNAL */
    reg [NW-1:0]       stk_coefs [0:LEVELS];
    reg [NMAX-1:0]     stk_mask  [0:LEVELS];
    reg [1:0]          tried     [0:LEVELS];
    reg [PW-1:0]       r;
    reg [NMAX-1:0]     m;

    assign in_ready  = (state == IDLE);
    assign out_valid = (state == DONE);

    // The step from the cell at `lvl` toward child `bit`: every live node (others copied).
    wire [1:0]    t = tried[lvl];
    wire          bit_c = t[0] ^ !front;                 // front: near (0) first
    wire [VB-1:0] dl = start - lvl - 1'b1;               // descent: the path's bit
    wire          bit_d = scell[dl];
    wire          bit_s = (state == DESCEND) ? bit_d : bit_c;
    wire [NW-1:0] parent_c = stk_coefs[lvl];
    wire [NMAX-1:0] mask_c = stk_mask[lvl];
    wire [NW-1:0] stepped, child;
    genvar g;
    generate
        for (g = 0; g < NMAX; g = g + 1) begin : nodes_step
            wire [10*W-1:0] out_g;
            depth_step #(.W(W), .SIGNED(SIGNED), .ROUND(ROUND), .OVERFLOW(OVERFLOW))
                step (.pa(parent_c[g*10*W +: 10*W]), .k_pos(bit_s), .ch(out_g));
            assign stepped[g*10*W +: 10*W] = mask_c[g] ? out_g : parent_c[g*10*W +: 10*W];
        end
        if (RENORM != 0) begin : bfp
            /* verilator lint_off UNUSEDSIGNAL */
            wire shifted;
            /* verilator lint_on UNUSEDSIGNAL */
            renormalize #(.W(W), .FRAC(FRAC_I), .SIGNED(SIGNED), .ROUND(ROUND),
                          .OVERFLOW(OVERFLOW), .NMAX(NMAX), .PB(PB))
                renorm (.nodes_in(stepped), .mask(mask_c), .parents(parents),
                        .nodes_out(child), .shifted(shifted));
        end else begin : no_bfp
            assign child = stepped;
        end
    endgenerate

    // Range cull of the candidate child c = 2 cell + bit at level lvl + 1.
    wire [VB-1:0] span = levels - lvl - 1'b1;
    wire [CW-1:0] c = {cur[CW-2:0], bit_c};
    wire          culled = (c < (lo >> span)) || (c > (hi >> span));

    // The tested cell: stk_coefs[lvl + 1], its bound R and mask (perturbation max unit).
    wire [NW-1:0] cell_coefs = stk_coefs[lvl + 1'b1];
    wire [W-1:0]  upper;
    wire          outside;
    envelope_tester_dp #(
        .W(W), .FRAC(FRAC_I), .SIGNED(SIGNED), .ROUND(ROUND), .OVERFLOW(OVERFLOW),
        .RW(PW), .RFRAC(PFRAC_I), .RSIGNED(PSIGNED)
    ) test (.coefs(cell_coefs[10*W-1:0]), .r_in(r), .tight(tight), .upper(upper),
            .outside(outside));
    /* verilator lint_off UNUSEDSIGNAL */
    wire [W-1:0] upper_unused = upper;
    /* verilator lint_on UNUSEDSIGNAL */

    wire            pmu_in_ready, pmu_out_valid;
    wire [PW-1:0]   pmu_r;
    wire [NMAX-1:0] pmu_mask;
    generate
        if (NMAX > 1) begin : pmu
            perturbation_max #(
                .W(W), .FRAC(FRAC_I), .SIGNED(SIGNED), .ROUND(ROUND), .OVERFLOW(OVERFLOW),
                .PW(PW), .PFRAC(PFRAC_I), .PSIGNED(PSIGNED), .PROUND(PROUND),
                .POVERFLOW(POVERFLOW), .NMAX(NMAX), .NB(NB), .PB(PB)
            ) unit (
                .clk(clk), .rst(rst),
                .in_valid(state == PMU_IN), .in_ready(pmu_in_ready),
                .in_tight(tight), .in_nodes(nodes), .in_mask(mask_c),
                .in_parents(parents), .in_coefs(cell_coefs),
                .out_valid(pmu_out_valid), .out_ready(state == PMU_OUT),
                .out_r(pmu_r), .out_mask(pmu_mask)
            );
        end else begin : no_pmu
            assign pmu_in_ready = 1'b1;
            assign pmu_out_valid = 1'b1;
            assign pmu_r = {PW{1'b0}};
            assign pmu_mask = mask_c;
        end
    endgenerate

    // Where the search starts: the common ancestor of lo and hi (restrict), else the root.
    reg [VB-1:0] differ;
    integer b;
    always @* begin
        differ = {VB{1'b0}};
        for (b = 0; b < CW; b = b + 1)
            if ((lo[b] ^ hi[b]) != 1'b0) differ = b[VB-1:0] + 1'b1;
        if (differ > levels) differ = levels;
    end

    wire last_level = (lvl + 1'b1 == levels);
    always @(posedge clk) begin
        if (rst) begin
            state <= IDLE;
        end else begin
            case (state)
                IDLE: if (in_valid) begin
                    narrow  <= in_within;
                    tight   <= in_tight;
                    levels  <= in_levels[VB-1:0];
                    lo      <= {1'b0, in_leaf_lo};
                    hi      <= {1'b0, in_leaf_hi};
                    nodes   <= in_nodes;
                    parents <= in_parents;
                    stk_coefs[0] <= in_coefs;
                    stk_mask[0]  <= in_mask;
                    state   <= START;
                end
                START: begin
                    front <= 1'b1;
                    lvl   <= {VB{1'b0}};
                    tried[0] <= 2'd0;
                    if (!narrow) begin
                        start <= {VB{1'b0}};
                        scell <= {CW{1'b0}};
                        cur  <= {CW{1'b0}};
                        state <= (levels == 0) ? DONE : CHOOSE;
                        out_found <= 1'b1;                 // levels = 0: the root cell
                        out_first <= {LEVELS{1'b0}};
                        out_last  <= {LEVELS{1'b0}};
                    end else if (lo > hi || levels == 0) begin
                        out_found <= 1'b0;
                        out_first <= {LEVELS{1'b0}};
                        out_last  <= {LEVELS{1'b0}};
                        state <= DONE;
                    end else begin
                        start <= levels - differ;
                        scell <= lo >> differ;
                        cur  <= lo >> differ;
                        if (differ == 0) begin           // a single leaf: found as it is
                            out_found <= 1'b1;
                            out_first <= lo[LEVELS-1:0];
                            out_last  <= lo[LEVELS-1:0];
                            state <= DONE;
                        end else begin
                            state <= (levels == differ) ? CHOOSE : DESCEND;
                        end
                    end
                end
                DESCEND: begin                           // one step down the path, no test
                    stk_coefs[lvl + 1'b1] <= child;
                    stk_mask[lvl + 1'b1]  <= mask_c;
                    lvl <= lvl + 1'b1;
                    if (lvl + 1'b1 == start) begin
                        tried[start] <= 2'd0;
                        state <= CHOOSE;
                    end
                end
                CHOOSE: begin
                    if (t == 2'd2) begin
                        if (lvl == start) begin          // this search found nothing
                            out_found <= 1'b0;
                            out_first <= {LEVELS{1'b0}};
                            out_last  <= {LEVELS{1'b0}};
                            state <= DONE;
                        end else begin                   // back to the parent's next child
                            lvl  <= lvl - 1'b1;
                            cur <= cur >> 1;
                        end
                    end else begin
                        tried[lvl] <= t + 1'b1;
                        if (!culled) begin
                            stk_coefs[lvl + 1'b1] <= child;
                            cand <= c;
                            r <= {PW{1'b0}};
                            m <= mask_c;
                            state <= (nodes > 1) ? PMU_IN : TEST;
                        end
                    end
                end
                PMU_IN:  if (pmu_in_ready) state <= PMU_OUT;
                PMU_OUT: if (pmu_out_valid) begin
                    r <= pmu_r;
                    m <= pmu_mask;
                    state <= TEST;
                end
                TEST: begin
                    if (outside) begin
                        state <= CHOOSE;
                    end else if (last_level) begin
                        if (front) begin                 // first entry found: now the last exit
                            first <= cand[LEVELS-1:0];
                            front <= 1'b0;
                            lvl   <= start;
                            cur  <= scell;
                            tried[start] <= 2'd0;
                            state <= CHOOSE;
                        end else begin
                            out_found <= 1'b1;
                            out_first <= first;
                            out_last  <= cand[LEVELS-1:0];
                            state <= DONE;
                        end
                    end else begin                       // into the child
                        lvl  <= lvl + 1'b1;
                        cur <= cand;
                        tried[lvl + 1'b1] <= 2'd0;
                        stk_mask[lvl + 1'b1] <= m;
                        state <= CHOOSE;
                    end
                end
                default: if (out_ready) state <= IDLE;   // DONE
            endcase
        end
    end
endmodule
