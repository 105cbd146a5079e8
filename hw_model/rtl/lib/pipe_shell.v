// The handshake of a unit whose datapath takes LATENCY cycles and accepts a new
// transaction at most every INTERVAL cycles (its initiation interval).
//
// Handshake (every unit of hw_model/rtl): a beat moves on a rising edge of clk where
// valid and ready are both high; valid, once raised, stays high with its data unchanged
// until that edge; ready may depend on the other side's valid. Here in_ready =
// out_ready-or-room and the interval count, so a result appears on out_* LATENCY
// cycles after its input was taken (0: in the same cycle, combinationally) when out_ready
// holds, and later by the cycles it is held back. The datapath's result for in_data is
// fed to in_data; the shell only delays it (retiming moves the registers into the
// datapath). Every register is cleared by rst (synchronous, active high).
`timescale 1ns / 1ps
module pipe_shell #(
    parameter DW       = 8,   // data bits
    parameter LATENCY  = 2,   // cycles from input beat to output (0..)
    parameter INTERVAL = 1    // cycles between input beats (1..)
) (
    input  wire          clk,
    input  wire          rst,
    input  wire          in_valid,
    output wire          in_ready,
    input  wire [DW-1:0] in_data,
    output wire          out_valid,
    input  wire          out_ready,
    output wire [DW-1:0] out_data
);
    localparam CW = (INTERVAL > 1) ? $clog2(INTERVAL) : 1;
    reg  [CW-1:0] wait_n;                         // cycles until the next beat may go in
    wire          gap_ok = (wait_n == {CW{1'b0}});
    wire          take = in_valid && in_ready;
    always @(posedge clk) begin
        if (rst)
            wait_n <= {CW{1'b0}};
        else if (take)
            wait_n <= INTERVAL[CW-1:0] - 1'b1;
        else if (!gap_ok)
            wait_n <= wait_n - 1'b1;
    end

    generate
        if (LATENCY == 0) begin : comb
            assign in_ready  = out_ready && gap_ok;
            assign out_valid = in_valid && gap_ok;
            assign out_data  = in_data;
        end else begin : regs
            reg [LATENCY-1:0] v;                  // stage k holds a beat
            reg [DW-1:0]      d [0:LATENCY-1];
            wire advance = !v[LATENCY-1] || out_ready;
            assign in_ready  = advance && gap_ok;
            assign out_valid = v[LATENCY-1];
            assign out_data  = d[LATENCY-1];
            integer k;
            always @(posedge clk) begin
                if (rst) begin
                    v <= {LATENCY{1'b0}};
                end else if (advance) begin
                    v[0] <= take;
                    for (k = 1; k < LATENCY; k = k + 1)
                        v[k] <= v[k-1];
                end
            end
            always @(posedge clk) begin
                if (advance) begin
                    d[0] <= in_data;
                    for (k = 1; k < LATENCY; k = k + 1)
                        d[k] <= d[k-1];
                end
            end
        end
    endgenerate
endmodule
