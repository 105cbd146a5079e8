`timescale 1ns / 1ps
// The traversal contexts, their depth-first stacks, dispatch into ctx_to_ct, and the
// memory channel (docs/hardware.md §Contexts, stacks and stealing, §Memory). They act
// last in the cycle: first the envelope tester's finished tiles push their children
// onto their contexts' stacks (spilling the oldest entries to memory while the stack
// or the shared coefficient buffer has no room) and free their contexts; then, in
// round-robin order from the last context that issued plus one, every idle context
// whose stack ran dry asks memory for its last spilled entry, the first idle context
// with nothing at all steals the oldest tile of the first other context that can spare
// one, and the first idle context holding a tile issues its top tile into ctx_to_ct
// when the link has room for its beats (after the coefficient transformer's pop this
// cycle). The link ctx_to_ct lives here, so that dispatch writes it as it decides.
//
// The memory channel is first come first served in request order: the framebuffer's
// write, the root solver's record read (mem_in), then the spills and refills here; its
// state is when it frees, in ticks of 1/65536 byte (MEM_BW ticks a cycle).
module pl_contexts #(
    parameter integer CONTEXTS = 8,
    parameter integer STACK_DEPTH = 32,
    parameter integer COEF_BUF = 65536,
    parameter integer SPILL_MAX = 1,
    parameter integer NT = 16,
    parameter integer D_LINK = 4,
    parameter integer BEAT_W = 512,
    parameter integer COEF_BITS = 48,
    parameter integer N_TILES = 1,
    parameter integer MEM_BW = 2097152,
    parameter integer MEM_LAT = 100,
    parameter integer SCENE_HELD = 0,
    parameter integer NR = 4
) (
    input  wire               clk,
    input  wire               rst,
    input  wire [63:0]        now,
    input  wire               count_en,
    // From the envelope tester.
    input  wire [7:0]         tp_n,
    input  wire [NT*IW-1:0]   tp_item,
    input  wire [NT*8-1:0]    tp_j,
    input  wire [7:0]         rel_n,
    input  wire [NR*8-1:0]    rel_ctx,
    // ctx_to_ct, to the coefficient transformer.
    output wire               head_ok,
    output wire [IW-1:0]      head_item,
    input  wire               pop,
    output reg  [31:0]        occ_max,
    output reg  [63:0]        occ_sum,
    // The memory channel.
    input  wire [63:0]        mem_in,
    output reg  [63:0]        mem_free,
    output reg  [63:0]        spills,
    output reg  [63:0]        refills
);
`include "pl_defs.vh"
    // The parameters in 64-bit arithmetic.
    localparam [63:0] COEF_BUF_W = 64'(COEF_BUF);
    localparam [63:0] MEM_BW_W = 64'(MEM_BW);
    localparam [63:0] MEM_LAT_W = 64'(MEM_LAT);
    localparam [63:0] SCENE_HELD_W = 64'(SCENE_HELD);
    // The clocked blocks compute with blocking temporaries and commit state with <=
    // (pl_contexts: its stacks are working state of one block, as a software step).
    /* verilator lint_off BLKSEQ */
    localparam integer N = CONTEXTS;
    localparam integer SD = STACK_DEPTH;
    localparam integer LW = 80;  // a stack entry: {id[47:0], line[31:0]}

    reg [191:0] trom [0:N_TILES-1];
`ifndef SYNTHESIS
    reg [8*1024-1:0] dir, path;
    initial begin
        if ($value$plusargs("trace=%s", dir)) begin
            $sformat(path, "%0s/tiles.hex", dir);
            $readmemh(path, trom);
        end
    end
`endif
    /* verilator lint_off UNUSEDSIGNAL */
    function automatic [31:0] b32(input [63:0] v);
        b32 = v[31:0];
    endfunction
    function automatic [63:0] ebytes(input [LW-1:0] e);
        ebytes = pl_bytes(64'd64 + {32'd0, trom[e[31:0]][47:16]} * 64'd10 * COEF_BITS);
    endfunction
    function automatic [31:0] ebeats(input [LW-1:0] e);
        ebeats = pl_beats(64'd64 + {32'd0, trom[e[31:0]][47:16]} * 64'd10 * COEF_BITS, BEAT_W);
    endfunction
    /* verilator lint_on UNUSEDSIGNAL */

    // Stacks: a ring per context (bottom, length); spilled entries, oldest first; a
    // refill under way; a tile in flight.
    reg [LW-1:0] stk [0:N*SD-1];
    reg [31:0]   s_bot [0:N-1];
    reg [31:0]   s_len [0:N-1];
    reg [LW-1:0] spl [0:N*SPILL_MAX-1];
    reg [31:0]   sp_n [0:N-1];
    reg          rf_v [0:N-1];
    reg [63:0]   rf_at [0:N-1];
    reg [LW-1:0] rf_e [0:N-1];
    reg          infl [0:N-1];
    reg [63:0]   pool;
    reg [31:0]   rr;

    // ctx_to_ct.
    localparam integer AW = (D_LINK <= 1) ? 1 : $clog2(D_LINK);
    localparam integer RSZ = 1 << AW;
    reg [IW-1:0] q_item [0:RSZ-1];
    reg [63:0]   q_ready [0:RSZ-1];
    reg [31:0]   q_beats [0:RSZ-1];
    reg [AW-1:0] q_head;
    reg [AW:0]   q_len;
    reg [31:0]   q_occ;
    reg [63:0]   q_tail;
    assign head_ok = (q_len != 0) && (q_ready[q_head] <= now);
    assign head_item = q_item[q_head];

    // The channel: a request of `bytes` from cycle `now`.
    function automatic [63:0] xfer(input [63:0] m, input [63:0] bytes);
        xfer = ((now * MEM_BW_W > m) ? now * MEM_BW_W : m) + bytes * 64'd65536;
    endfunction

    integer p, i, k, d, jj, seq, thief, ready;
    reg [LW-1:0] e, top;
    reg [63:0] m, b, at;
    reg [31:0] o, bt, need;
    /* verilator lint_off UNUSEDSIGNAL */
    reg [31:0] pos;
    /* verilator lint_on UNUSEDSIGNAL */
    reg [AW:0] ql;
    reg [7:0] ci;
    reg [63:0] nsp, nrf;
    always @(posedge clk) begin
        if (rst) begin
            for (i = 0; i < N; i = i + 1) begin
                s_bot[i] = 0;
                s_len[i] = 0;
                sp_n[i] = 0;
                rf_v[i] = 0;
                rf_at[i] = 0;
                infl[i] = 0;
            end
            // The root's coefficient sets come from memory, then the records the
            // primitive buffer holds.
            b = ebytes({48'd0, 32'd0});
            m = b * 64'd65536;
            rf_v[0] = 1;
            rf_at[0] = (m + MEM_BW_W - 1) / MEM_BW_W + MEM_LAT_W;
            rf_e[0] = {48'd0, 32'd0};
            mem_free <= m + SCENE_HELD_W * 64'd65536;
            pool = 0;
            rr = 0;
            q_head <= 0;
            q_len <= 0;
            q_occ <= 0;
            q_tail <= 0;
            occ_max <= 0;
            occ_sum <= 0;
            spills <= 0;
            refills <= 0;
        end else begin
            m = mem_in;
            nsp = spills;
            nrf = refills;
            seq = 0;
            // The envelope tester's children, in its order.
            for (p = 0; p < NT; p = p + 1) begin
                if (p < {24'd0, tp_n}) begin
                    ci = tp_item[p*IW +: 8];
                    i = {24'd0, ci};
                    e = tp_item[p*IW + 8 +: LW];
                    b = ebytes(e);
                    for (k = 0; k < SD; k = k + 1) begin
                        if ((s_len[i] >= SD || pool + b > COEF_BUF_W) && s_len[i] > 0) begin
                            top = stk[i*SD + s_bot[i]];
                            s_bot[i] = (s_bot[i] + 1) % SD;
                            s_len[i] = s_len[i] - 1;
                            pool = pool - ebytes(top);
                            m = xfer(m, ebytes(top));
                            spl[i*SPILL_MAX + sp_n[i]] = top;
                            sp_n[i] = sp_n[i] + 1;
                            nsp = nsp + 1;
`ifdef VERILATOR
                            pl_event(now, 8, i, {16'd0, top[79:32]}, b32(ebytes(top)),
                                     (3 << 24) | ({24'd0, tp_j[p*8 +: 8]} << 12) | (16 + seq));
`endif
                            seq = seq + 1;
                        end
                    end
                    if (s_len[i] < SD && pool + b <= COEF_BUF_W) begin
                        stk[i*SD + (s_bot[i] + s_len[i]) % SD] = e;
                        s_len[i] = s_len[i] + 1;
                        pool = pool + b;
`ifdef VERILATOR
                        pl_event(now, 5, i, {16'd0, e[79:32]}, 0,
                                 (3 << 24) | ({24'd0, tp_j[p*8 +: 8]} << 12) | (16 + seq));
`endif
                    end else begin
                        m = xfer(m, b);
                        spl[i*SPILL_MAX + sp_n[i]] = e;
                        sp_n[i] = sp_n[i] + 1;
                        nsp = nsp + 1;
`ifdef VERILATOR
                        pl_event(now, 8, i, {16'd0, e[79:32]}, b32(b),
                                 (3 << 24) | ({24'd0, tp_j[p*8 +: 8]} << 12) | (16 + seq));
`endif
                    end
                    seq = seq + 1;
                end
            end
            for (p = 0; p < NR; p = p + 1)
                if (p < {24'd0, rel_n}) infl[{24'd0, rel_ctx[p*8 +: 8]} % N] = 0;
            // Dispatch.
            seq = 0;
            thief = -1;
            ready = -1;
            for (k = 0; k < N; k = k + 1) begin
                i = (rr + k) % N;
                if (!infl[i]) begin
                    if (s_len[i] == 0 && !rf_v[i] && sp_n[i] > 0) begin
                        sp_n[i] = sp_n[i] - 1;
                        top = spl[i*SPILL_MAX + sp_n[i]];
                        m = xfer(m, ebytes(top));
                        at = (m + MEM_BW_W - 1) / MEM_BW_W + MEM_LAT_W;
                        rf_v[i] = 1;
                        rf_at[i] = at;
                        rf_e[i] = top;
                        nrf = nrf + 1;
`ifdef VERILATOR
                        pl_event(now, 9, i, {16'd0, top[79:32]}, b32(at - now), (6 << 24) | seq);
`endif
                        seq = seq + 1;
                    end
                    if (s_len[i] == 0 && sp_n[i] == 0 && !rf_v[i]) begin
                        if (thief < 0) thief = k;
                    end else if (s_len[i] > 0 || (rf_v[i] && rf_at[i] <= now)) begin
                        if (ready < 0) ready = k;
                    end
                end
            end
            if (thief >= 0) begin
                i = (rr + thief) % N;
                jj = -1;
                for (d = 1; d < N; d = d + 1) begin
                    if (jj < 0) begin
                        k = (i + d) % N;
                        need = infl[k] ? 1 : 2;
                        if (s_len[k] >= need) jj = k;
                    end
                end
                if (jj >= 0) begin
                    top = stk[jj*SD + s_bot[jj]];
                    s_bot[jj] = (s_bot[jj] + 1) % SD;
                    s_len[jj] = s_len[jj] - 1;
                    stk[i*SD + s_bot[i]] = top;
                    s_len[i] = 1;
`ifdef VERILATOR
                    pl_event(now, 7, i, {16'd0, top[79:32]}, jj, (6 << 24) | seq);
`endif
                    seq = seq + 1;
                    if (ready < 0 || thief < ready) ready = thief;
                end
            end
            // ctx_to_ct after the coefficient transformer's pop.
            o = q_occ;
            ql = q_len;
            if (pop && head_ok) begin
                o = o - q_beats[q_head];
                ql = ql - 1'b1;
                q_head <= q_head + 1'b1;
            end
            if (ready >= 0) begin
                i = (rr + ready) % N;
                if (s_len[i] > 0) top = stk[i*SD + (s_bot[i] + s_len[i] - 1) % SD];
                else top = rf_e[i];
                bt = ebeats(top);
                if (o + bt <= D_LINK || o == 0) begin
                    if (s_len[i] > 0) begin
                        s_len[i] = s_len[i] - 1;
                        pool = pool - ebytes(top);
                    end else begin
                        rf_v[i] = 0;
                    end
                    infl[i] = 1;
                    at = ((q_tail > now) ? q_tail : now) + {32'd0, bt};
                    pos = {{(32-AW){1'b0}}, q_head + q_len[AW-1:0]};
                    q_item[pos[AW-1:0]] <= {top, i[7:0]};
                    q_ready[pos[AW-1:0]] <= at;
                    q_beats[pos[AW-1:0]] <= bt;
                    q_tail <= at;
                    o = o + bt;
                    ql = ql + 1'b1;
`ifdef VERILATOR
                    pl_event(now, 6, i, {16'd0, top[79:32]}, 0, (6 << 24) | seq);
                    pl_event(now, 3, 0, {16'd0, top[79:32]}, bt, (6 << 24) | (seq + 1));
`endif
                    rr = (i + 1) % N;
                end
            end
            q_occ <= o;
            q_len <= ql;
            if (count_en) begin
                occ_sum <= occ_sum + {32'd0, o};
                if (o > occ_max) occ_max <= o;
            end
            mem_free <= m;
            spills <= nsp;
            refills <= nrf;
        end
    end
endmodule
