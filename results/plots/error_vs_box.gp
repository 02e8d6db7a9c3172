set terminal pngcairo noenhanced size 1500,480 font 'sans,10'
set output 'results/plots/error_vs_box.png'
set datafile missing 'NaN'
set multiplot layout 1,3 title "|error| per axis vs box (default, ~36 pairs per level and method; solid mean, dashed p95)"
set grid
set key top left
set xtics rotate by -30
set yrange [0:*]
set xrange [-0.5:5.5]
set xlabel "box level"
set ylabel '|error| (mm)'
set title 'length'
plot 'results/plots/error_vs_box.dat' using 1:3:xtic(2) with linespoints lw 2 lc 1 pt 7 title "paper mean", '' using 1:4 with linespoints lw 1 dt 2 lc 1 pt 6 title "paper p95", 'results/plots/error_vs_box.dat' using 1:9:xtic(2) with linespoints lw 2 lc 2 pt 7 title "robust mean", '' using 1:10 with linespoints lw 1 dt 2 lc 2 pt 6 title "robust p95"
set title 'width'
plot 'results/plots/error_vs_box.dat' using 1:5:xtic(2) with linespoints lw 2 lc 1 pt 7 title "paper mean", '' using 1:6 with linespoints lw 1 dt 2 lc 1 pt 6 title "paper p95", 'results/plots/error_vs_box.dat' using 1:11:xtic(2) with linespoints lw 2 lc 2 pt 7 title "robust mean", '' using 1:12 with linespoints lw 1 dt 2 lc 2 pt 6 title "robust p95"
set title 'height'
plot 'results/plots/error_vs_box.dat' using 1:7:xtic(2) with linespoints lw 2 lc 1 pt 7 title "paper mean", '' using 1:8 with linespoints lw 1 dt 2 lc 1 pt 6 title "paper p95", 'results/plots/error_vs_box.dat' using 1:13:xtic(2) with linespoints lw 2 lc 2 pt 7 title "robust mean", '' using 1:14 with linespoints lw 1 dt 2 lc 2 pt 6 title "robust p95"
unset multiplot
