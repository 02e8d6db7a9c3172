set terminal pngcairo noenhanced size 1500,480 font 'sans,10'
set output 'results/broad/plots/reliability.png'
set datafile missing 'NaN'
set multiplot layout 1,3 title "Sigma reliability (broad): fraction of runs with |error| <= z sigma vs the Gaussian's coverage at z (diagonal: calibrated; above: sigma too wide; below: too narrow)"
set grid
set key top left
set xrange [0:1]
set yrange [0:1]
set size ratio -1
set xlabel 'expected coverage'
set ylabel 'observed coverage'
set title 'length'
plot x with lines dt 2 lc rgb 'grey' title 'calibrated', 'results/broad/plots/reliability.dat' using 1:3 with lines lw 2 lc 1 title "robust (243 runs)"
set title 'width'
plot x with lines dt 2 lc rgb 'grey' title 'calibrated', 'results/broad/plots/reliability.dat' using 1:4 with lines lw 2 lc 1 title "robust (243 runs)"
set title 'height'
plot x with lines dt 2 lc rgb 'grey' title 'calibrated', 'results/broad/plots/reliability.dat' using 1:5 with lines lw 2 lc 1 title "robust (243 runs)"
unset multiplot
