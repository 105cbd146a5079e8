// Perturbation max unit (eq. 12): one shell's perturbation tree over a box, as
// src/units/perturbation_max.rs `bound` defines it. In: the node coefficients over the
// box, the tree (each node's parent), the live mask and the envelope test; out: the bound
// R of the base's perturbations (perturbation format) and the new live mask.
//
//   for k = nodes-1 .. 1, k live:   u = acc[k] + cast(upper(node k))   (perturbation fmt)
//                                   u < 0:  clear k from the mask (out of play)
//                                   else:   acc[parent[k]] += u * u
//   for k = 1 .. nodes-1:           parent[k] dead: clear k (a dead subtree)
//   R = acc[0]
//
// upper() is envelope_bound.v in the coefficient format; cast, product and sum round and
// overflow in the perturbation format. Buses: node k's ten coefficients at
// in_coefs[k*10*W +: 10*W] (a11 highest, as envelope_bound.v), node k's parent at
// in_parents[k*PB +: PB] (slot 0 unused), mask bit k for node k.
//
// Handshake (lib/pipe_shell.v's rules): in_ready while idle; the result is held on out_*
// with out_valid until out_ready. Latency: 2*nodes - 1 cycles from the input beat to
// out_valid (1 for nodes <= 1), one node per cycle in each loop; a new input is taken
// the cycle after the result leaves.
`timescale 1ns / 1ps
module perturbation_max #(
    parameter W         = 48,  // coefficient format: word bits
    parameter FRAC      = 40,  //   fractional bits
    parameter SIGNED    = 1,
    parameter ROUND     = 0,
    parameter OVERFLOW  = 1,
    parameter PW        = 48,  // perturbation format: word bits
    parameter PFRAC     = 24,
    parameter PSIGNED   = 1,
    parameter PROUND    = 0,
    parameter POVERFLOW = 1,
    parameter NMAX      = 4,   // most nodes of a tree (mask bits)
    parameter NB        = 3,   // node-count bits
    parameter PB        = 6    // parent-index bits
) (
    input  wire                 clk,
    input  wire                 rst,
    input  wire                 in_valid,
    output wire                 in_ready,
    input  wire                 in_tight,
    input  wire [NB-1:0]        in_nodes,
    input  wire [NMAX-1:0]      in_mask,
    input  wire [NMAX*PB-1:0]   in_parents,
    input  wire [NMAX*10*W-1:0] in_coefs,
    output wire                 out_valid,
    input  wire                 out_ready,
    output wire [PW-1:0]        out_r,
    output wire [NMAX-1:0]      out_mask
);
    // Yosys's chparam gives the format parameters as unsigned values; as integers the
    // conversions' shifts (IFRAC - FRAC, negative when bits are appended) stay signed.
    localparam integer FRAC_I = FRAC, PFRAC_I = PFRAC;
    localparam KB = (NMAX > 1) ? $clog2(NMAX) : 1;   // node-index bits
    localparam [1:0] IDLE = 2'd0, BOUND = 2'd1, PRUNE = 2'd2, DONE = 2'd3;

    reg [1:0]           state;
    reg                 tight;
    reg [KB-1:0]        last;    // nodes - 1 (nodes <= NMAX)
    reg [NMAX-1:0]      mask;
    reg [NMAX*PB-1:0]   parents;
    reg [NMAX*10*W-1:0] coefs;
    reg [PW-1:0]        acc [0:NMAX-1];
    reg [KB-1:0]        k;

    assign in_ready  = (state == IDLE);
    assign out_valid = (state == DONE);
    assign out_r     = acc[0];
    assign out_mask  = mask;

    // Node k's bound, cast into the perturbation format, its sum and square.
    wire [W-1:0]  upper;
    wire [PW-1:0] upper_p, u, uu, acc_p;
    /* verilator lint_off UNUSEDSIGNAL */
    wire [PB-1:0] parent_k = parents[k*PB +: PB];   // < NMAX: the high bits are 0
    /* verilator lint_on UNUSEDSIGNAL */
    wire [KB-1:0] p_k = parent_k[KB-1:0];
    envelope_bound #(.W(W), .SIGNED(SIGNED), .ROUND(ROUND), .OVERFLOW(OVERFLOW))
        bound (.coefs(coefs[k*10*W +: 10*W]), .tight(tight), .upper(upper));
    fx_cast #(.SW(W), .SFRAC(FRAC_I), .SSIGNED(SIGNED), .W(PW), .FRAC(PFRAC_I),
              .SIGNED(PSIGNED), .ROUND(PROUND), .OVERFLOW(POVERFLOW))
        cast (.x(upper), .q(upper_p));
    fx_add #(.W(PW), .SIGNED(PSIGNED), .OVERFLOW(POVERFLOW))
        add_u (.x(acc[k]), .y(upper_p), .q(u));
    fx_mul #(.W(PW), .FRAC(PFRAC_I), .SIGNED(PSIGNED), .ROUND(PROUND), .OVERFLOW(POVERFLOW))
        square (.x(u), .y(u), .q(uu));
    fx_add #(.W(PW), .SIGNED(PSIGNED), .OVERFLOW(POVERFLOW))
        add_p (.x(acc[p_k]), .y(uu), .q(acc_p));
    wire u_neg = (PSIGNED != 0) && u[PW-1];

    integer q;
    always @(posedge clk) begin
        if (rst) begin
            state <= IDLE;
        end else begin
            case (state)
                IDLE: if (in_valid) begin
                    tight   <= in_tight;
                    last    <= in_nodes[KB-1:0] - 1'b1;
                    mask    <= in_mask;
                    parents <= in_parents;
                    coefs   <= in_coefs;
                    for (q = 0; q < NMAX; q = q + 1)
                        acc[q] <= {PW{1'b0}};
                    k     <= in_nodes[KB-1:0] - 1'b1;
                    state <= (in_nodes > 1) ? BOUND : DONE;
                end
                BOUND: begin
                    if (mask[k]) begin
                        if (u_neg)
                            mask[k] <= 1'b0;
                        else
                            acc[p_k] <= acc_p;
                    end
                    if (k == 1) begin
                        k <= 1;
                        state <= PRUNE;
                    end else begin
                        k <= k - 1'b1;
                    end
                end
                PRUNE: begin
                    if (!mask[p_k])
                        mask[k] <= 1'b0;
                    if (k == last)
                        state <= DONE;
                    else
                        k <= k + 1'b1;
                end
                default: if (out_ready) state <= IDLE;   // DONE
            endcase
        end
    end
endmodule
