; cafÃ© Â°C
G1 X1 (° latin-1 degree)
(été)G1 Y2
