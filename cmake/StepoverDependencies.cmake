# Every dependency of the design, found up front. A missing one fails configuration
# with the Debian package that provides it (scripts/setup.sh installs them all).
macro(stepover_require pkg debian)
  find_package(${pkg} ${ARGN} QUIET)
  if(NOT ${pkg}_FOUND)
    message(FATAL_ERROR "stepover: ${pkg} not found. Install the Debian package '${debian}' "
                        "(or run scripts/setup.sh, which installs every dependency).")
  endif()
endmacro()

stepover_require(embree libembree-dev 3)
# imgcodecs (with GDAL, GDCM, ... ~115 shared libraries) only in the module
# stepover-opencv.so and the tests: the program reads and writes PNG and JPEG itself,
# through libpng and libjpeg (core/image_codecs.h).
stepover_require(OpenCV libopencv-dev 4 COMPONENTS core imgproc imgcodecs features2d calib3d)
stepover_require(PNG libpng-dev)
stepover_require(JPEG libjpeg62-turbo-dev)
# The OpenCV peers of eval-real (contrib: ximgproc's WLS filter, stereo's QuasiDenseStereo;
# in the module stepover-opencv.so).
stepover_require(OpenCV libopencv-contrib-dev 4 COMPONENTS ximgproc stereo)
stepover_require(Eigen3 libeigen3-dev 3.3 NO_MODULE)
stepover_require(OpenEXR libopenexr-dev 3)
stepover_require(Ceres libceres-dev)
stepover_require(TBB libtbb-dev)
stepover_require(nlohmann_json nlohmann-json3-dev 3)
stepover_require(CLI11 libcli11-dev)
if(STEPOVER_TESTS)
  stepover_require(GTest libgtest-dev)
endif()
# PCL last: its config drags in VTK and Boost; only the components we use (in the module
# stepover-pcl.so).
stepover_require(PCL libpcl-dev 1.10 COMPONENTS common filters sample_consensus segmentation search kdtree io)
if(STEPOVER_BENCH)
  find_package(benchmark QUIET)
  if(NOT benchmark_FOUND)
    message(FATAL_ERROR "stepover: Google Benchmark not found. Install the Debian package 'libbenchmark-dev' "
                        "(or configure with -DSTEPOVER_BENCH=OFF).")
  endif()
endif()
