# Plots the .dat files written by scaling.sh: time and GFLOP/s against width and against batch.
#   gnuplot -e "dir='benchmarks/results'; threads='1'" benchmarks/scaling.gp
if (!exists("dir")) dir = "benchmarks/results"
if (!exists("threads")) threads = "1"
if (!exists("clock")) clock = "real"
set terminal pngcairo size 1200,900 font "sans,10" noenhanced
set output dir."/scaling.png"
set multiplot layout 2,2 title "SimBa critic (d_in 91, 2 blocks) forward+backward, ".threads." thread(s), ".clock." time"
set logscale x 2
set grid
set key top left
width = dir."/scaling_width.dat"
batch = dir."/scaling_batch.dat"
# Columns: 1 width, 2 batch, 3 GFLOP, 4-8 ms (simba, simba BLAS build, PyTorch, GEMMs OpenBLAS,
# GEMMs Eigen), 9-13 GFLOP/s in the same order. A missing series (no BLAS build) is NaN.
set logscale y 10
set xlabel "width h (batch 256)"
set ylabel "ms per forward+backward"
plot width u 1:4 w lp lw 2 t "simba (Eigen)", width u 1:5 w lp lw 2 t "simba (OpenBLAS build)", \
     width u 1:6 w lp lw 2 t "PyTorch 1.13", width u 1:7 w lp dt 2 t "its GEMMs, OpenBLAS", \
     width u 1:8 w lp dt 3 t "its GEMMs, Eigen"
unset logscale y
set ylabel "matrix-product GFLOP/s"
set yrange [0:*]
plot width u 1:9 w lp lw 2 t "simba (Eigen)", width u 1:10 w lp lw 2 t "simba (OpenBLAS build)", \
     width u 1:11 w lp lw 2 t "PyTorch 1.13", width u 1:12 w lp dt 2 t "its GEMMs, OpenBLAS", \
     width u 1:13 w lp dt 3 t "its GEMMs, Eigen"
set autoscale y
set logscale y 10
set xlabel "batch (width 512)"
set ylabel "ms per forward+backward"
plot batch u 2:4 w lp lw 2 t "simba (Eigen)", batch u 2:5 w lp lw 2 t "simba (OpenBLAS build)", \
     batch u 2:6 w lp lw 2 t "PyTorch 1.13", batch u 2:7 w lp dt 2 t "its GEMMs, OpenBLAS", \
     batch u 2:8 w lp dt 3 t "its GEMMs, Eigen"
unset logscale y
set ylabel "matrix-product GFLOP/s"
set yrange [0:*]
plot batch u 2:9 w lp lw 2 t "simba (Eigen)", batch u 2:10 w lp lw 2 t "simba (OpenBLAS build)", \
     batch u 2:11 w lp lw 2 t "PyTorch 1.13", batch u 2:12 w lp dt 2 t "its GEMMs, OpenBLAS", \
     batch u 2:13 w lp dt 3 t "its GEMMs, Eigen"
unset multiplot
