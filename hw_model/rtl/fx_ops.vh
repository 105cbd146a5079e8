// Fixed-point operations of one format, bit for bit as docs/fixed-point.md defines them:
// the exact result is formed in a wider integer, rounded to the format's LSB (ROUND:
// 0 trn, 1 rnd, 2 rnd_conv), then brought into the word (OVERFLOW: 0 wrap, 1 sat).
//
// Include this inside a module that declares the parameters W (word bits), SIGNED (1:
// two's complement, 0: unsigned), ROUND and OVERFLOW. Synthesizable Verilog-2005: every
// function is combinational, and every shift amount is a constant at its call site.

localparam FX_E = W + 3;                       // holds any sum or negation exactly
localparam signed [FX_E-1:0] FX_ONE  = 1;
localparam signed [FX_E-1:0] FX_ZERO = 0;

// A word as an exact integer (sign- or zero-extended).
function signed [FX_E-1:0] fx_ext;
    input [W-1:0] x;
    begin
        if (SIGNED != 0)
            fx_ext = {{(FX_E - W){x[W-1]}}, x};
        else
            fx_ext = {{(FX_E - W){1'b0}}, x};
    end
endfunction

// A rounded exact integer into the word: in range as it is, otherwise wrapped (the low W
// bits) or saturated to the nearest end.
function [W-1:0] fx_fit;
    input signed [FX_E-1:0] q;
    reg signed [FX_E-1:0] lo, hi;
    begin
        if (SIGNED != 0) begin
            lo = -(FX_ONE <<< (W - 1));
            hi = (FX_ONE <<< (W - 1)) - FX_ONE;
        end else begin
            lo = FX_ZERO;
            hi = (FX_ONE <<< W) - FX_ONE;
        end
        if (q < lo)
            fx_fit = (OVERFLOW != 0) ? lo[W-1:0] : q[W-1:0];
        else if (q > hi)
            fx_fit = (OVERFLOW != 0) ? hi[W-1:0] : q[W-1:0];
        else
            fx_fit = q[W-1:0];
    end
endfunction

// a + b (both of this format).
function [W-1:0] fx_add;
    input [W-1:0] a, b;
    begin
        fx_add = fx_fit(fx_ext(a) + fx_ext(b));
    end
endfunction

// -a.
function [W-1:0] fx_neg;
    input [W-1:0] a;
    begin
        fx_neg = fx_fit(-fx_ext(a));
    end
endfunction

// |a|.
function [W-1:0] fx_abs;
    input [W-1:0] a;
    reg signed [FX_E-1:0] x;
    begin
        x = fx_ext(a);
        fx_abs = fx_fit((x < FX_ZERO) ? -x : x);
    end
endfunction

// max(a, 0): a square term's contribution to the sign-aware bound.
function [W-1:0] fx_max0;
    input [W-1:0] a;
    begin
        fx_max0 = (fx_ext(a) < FX_ZERO) ? {W{1'b0}} : a;
    end
endfunction

// a * 2^-n (n >= 1), rounded as ROUND says.
function [W-1:0] fx_shr;
    input [W-1:0] a;
    input integer n;
    reg signed [FX_E-1:0] x, q, r, half;
    reg up;
    begin
        x = fx_ext(a);
        q = x >>> n;
        r = x & ((FX_ONE <<< n) - FX_ONE);
        half = FX_ONE <<< (n - 1);
        case (ROUND)
            1:       up = (r >= half);
            2:       up = (r > half) || ((r == half) && q[0]);
            default: up = 1'b0;
        endcase
        fx_shr = fx_fit(q + (up ? FX_ONE : FX_ZERO));
    end
endfunction

// a if pos, else -a: the sign of i, j = +-1 in eq. (9).
function [W-1:0] fx_sgn;
    input [W-1:0] a;
    input pos;
    begin
        fx_sgn = pos ? a : fx_neg(a);
    end
endfunction
