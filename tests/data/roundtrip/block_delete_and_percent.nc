%
/G0 X1 Y1
/ N5 G1 Z-1
%
