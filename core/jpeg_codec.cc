// JPEG through libjpeg(-turbo), mirroring OpenCV 4.6's JpegEncoder / JpegDecoder
// (core/image_codecs.h): Debian's OpenCV links the same libjpeg62-turbo, so the same
// calls give the same bytes.
//
// libjpeg reports errors through error_exit, which must not return: it longjmps to a
// setjmp point. As in png_codec.cc, every setjmp sits in a function that holds no object
// with a destructor and calls only libjpeg between the setjmp and its return; the
// buffers and the libjpeg structs' owners live in the callers.
#include <cstdio>  // jpeglib.h needs FILE and size_t first
#include <algorithm>
#include <csetjmp>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <new>
#include <stdexcept>

#include <jerror.h>
#include <jpeglib.h>

#include "core/error.h"
#include "core/image_codecs.h"

namespace stepover {
namespace {

struct JpegErrorManager {
  jpeg_error_mgr pub;
  jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
  bool truncated;  // the stream ended early (libjpeg went on with grey)
};

void JpegErrorExit(j_common_ptr cinfo) {
  auto* err = reinterpret_cast<JpegErrorManager*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, err->message);
  longjmp(err->jump, 1);
}

// Warnings (a corrupt but decodable stream, ...) are counted, not printed: the pixels
// are what libjpeg made of the stream, as in OpenCV, and the program's stderr stays its
// own. An early end of the stream is remembered (later warnings replace msg_code).
void JpegEmitMessage(j_common_ptr cinfo, int level) {
  if (level >= 0) return;  // trace messages
  auto* err = reinterpret_cast<JpegErrorManager*>(cinfo->err);
  ++err->pub.num_warnings;
  if (err->pub.msg_code == JWRN_JPEG_EOF) err->truncated = true;
}

jpeg_error_mgr* InitErrors(JpegErrorManager* err) {
  jpeg_std_error(&err->pub);
  err->pub.error_exit = JpegErrorExit;
  err->pub.emit_message = JpegEmitMessage;
  err->message[0] = '\0';
  err->truncated = false;
  return &err->pub;
}

// The compressed stream in memory: malloc'ed, grown by doubling (jpeg_mem_dest's buffer
// would dangle after an error half way).
struct JpegSink {
  jpeg_destination_mgr pub;
  unsigned char* data;
  size_t capacity;
};

void SinkInit(j_compress_ptr cinfo) {
  auto* sink = reinterpret_cast<JpegSink*>(cinfo->dest);
  sink->pub.next_output_byte = sink->data;
  sink->pub.free_in_buffer = sink->capacity;
}

boolean SinkEmpty(j_compress_ptr cinfo) {
  // Called with the whole buffer full.
  auto* sink = reinterpret_cast<JpegSink*>(cinfo->dest);
  auto* grown = static_cast<unsigned char*>(std::realloc(sink->data, sink->capacity * 2));
  if (!grown) ERREXIT1(cinfo, JERR_OUT_OF_MEMORY, 0);
  sink->data = grown;
  sink->pub.next_output_byte = grown + sink->capacity;
  sink->pub.free_in_buffer = sink->capacity;
  sink->capacity *= 2;
  return TRUE;
}

void SinkTerm(j_compress_ptr) {}

// What is compressed: 8-bit rows, grey or BGR (BGRA: the alpha dropped).
struct JpegSource {
  const unsigned char* data;
  size_t step;
  int width, height, channels;  // channels of `data`
  int quality;
  unsigned char* row;           // width * 3 bytes, for the RGB conversion
};

// OpenCV 4.6's JpegEncoder::write with {IMWRITE_JPEG_QUALITY, quality}.
bool JpegCompress(jpeg_compress_struct* cinfo, JpegErrorManager* err, JpegSink* sink, const JpegSource* s) {
  if (setjmp(err->jump)) return false;
  jpeg_create_compress(cinfo);
  sink->pub.init_destination = SinkInit;
  sink->pub.empty_output_buffer = SinkEmpty;
  sink->pub.term_destination = SinkTerm;
  cinfo->dest = &sink->pub;
  cinfo->image_width = static_cast<JDIMENSION>(s->width);
  cinfo->image_height = static_cast<JDIMENSION>(s->height);
  const int components = s->channels > 1 ? 3 : 1;
  cinfo->input_components = components;
  cinfo->in_color_space = components > 1 ? JCS_RGB : JCS_GRAYSCALE;
  jpeg_set_defaults(cinfo);
  cinfo->restart_interval = 0;
  jpeg_set_quality(cinfo, s->quality, TRUE /* baseline quantisation tables */);
  jpeg_start_compress(cinfo, TRUE);
  for (int y = 0; y < s->height; ++y) {
    const unsigned char* src = s->data + s->step * static_cast<size_t>(y);
    JSAMPROW row = const_cast<JSAMPROW>(src);
    if (s->channels > 1) {  // BGR(A) to RGB, as OpenCV converts
      for (int x = 0; x < s->width; ++x) {
        const unsigned char* p = src + static_cast<size_t>(x) * s->channels;
        s->row[3 * x] = p[2], s->row[3 * x + 1] = p[1], s->row[3 * x + 2] = p[0];
      }
      row = s->row;
    }
    jpeg_write_scanlines(cinfo, &row, 1);
  }
  jpeg_finish_compress(cinfo);
  return true;
}

bool JpegReadHeader(jpeg_decompress_struct* cinfo, JpegErrorManager* err, const unsigned char* data, size_t size) {
  if (setjmp(err->jump)) return false;
  jpeg_create_decompress(cinfo);
  jpeg_mem_src(cinfo, data, static_cast<unsigned long>(size));
  jpeg_read_header(cinfo, TRUE);
  return true;
}

// What is decompressed into: rows of `channels` 3 (BGR) or 1.
struct JpegTarget {
  unsigned char* data;
  size_t step;
  int channels;
  unsigned char* row;  // width * 4 bytes
};

// OpenCV 4.6's JpegDecoder::readData (without its CMYK branch).
bool JpegDecompress(jpeg_decompress_struct* cinfo, JpegErrorManager* err, const JpegTarget* t) {
  if (setjmp(err->jump)) return false;
  cinfo->out_color_space = t->channels > 1 ? JCS_RGB : JCS_GRAYSCALE;
  cinfo->out_color_components = t->channels;
  jpeg_start_decompress(cinfo);
  const JDIMENSION width = cinfo->output_width;
  for (JDIMENSION y = 0; y < cinfo->output_height; ++y) {
    JSAMPROW row = t->row;
    jpeg_read_scanlines(cinfo, &row, 1);
    unsigned char* dst = t->data + t->step * y;
    if (t->channels > 1) {
      for (JDIMENSION x = 0; x < width; ++x)
        dst[3 * x] = t->row[3 * x + 2], dst[3 * x + 1] = t->row[3 * x + 1], dst[3 * x + 2] = t->row[3 * x];
    } else {
      std::memcpy(dst, t->row, width);
    }
  }
  jpeg_finish_decompress(cinfo);
  return true;
}

struct CompressOwner {
  jpeg_compress_struct cinfo;
  ~CompressOwner() { jpeg_destroy_compress(&cinfo); }
};
struct DecompressOwner {
  jpeg_decompress_struct cinfo;
  ~DecompressOwner() { jpeg_destroy_decompress(&cinfo); }
};

}  // namespace

std::vector<unsigned char> EncodeJpeg(const cv::Mat& image, int quality) {
  STEPOVER_CHECK(image.depth() == CV_8U && (image.channels() == 1 || image.channels() == 3 || image.channels() == 4));
  STEPOVER_CHECK(!image.empty());
  JpegErrorManager err;
  CompressOwner owner;
  std::memset(&owner.cinfo, 0, sizeof owner.cinfo);  // jpeg_destroy_compress of a struct never created is a no-op
  owner.cinfo.err = InitErrors(&err);
  JpegSink sink;
  std::memset(&sink, 0, sizeof sink);
  sink.capacity = 1 << 16;
  sink.data = static_cast<unsigned char*>(std::malloc(sink.capacity));
  if (!sink.data) throw std::bad_alloc();
  std::vector<unsigned char> row(static_cast<size_t>(image.cols) * 3);
  const JpegSource source{image.data, image.step[0], image.cols, image.rows, image.channels(),
                          std::clamp(quality, 0, 100), row.data()};
  const bool ok = JpegCompress(&owner.cinfo, &err, &sink, &source);
  std::vector<unsigned char> out;
  if (ok) out.assign(sink.data, sink.data + (sink.capacity - sink.pub.free_in_buffer));
  std::free(sink.data);
  if (!ok) throw std::runtime_error(std::string("cannot encode a JPEG: ") + err.message);
  return out;
}

cv::Mat DecodeJpeg(const unsigned char* data, size_t size, bool color, const std::string& name) {
  JpegErrorManager err;
  DecompressOwner owner;
  std::memset(&owner.cinfo, 0, sizeof owner.cinfo);
  owner.cinfo.err = InitErrors(&err);
  auto fail = [&](const std::string& why) { return InputError(name, "", "a readable JPEG image (" + why + ")"); };
  if (size == 0) throw fail("the data is empty");
  if (!JpegReadHeader(&owner.cinfo, &err, data, size)) throw fail(err.message);
  if (owner.cinfo.num_components == 4) throw fail("a CMYK JPEG, which stepover does not decode itself");
  const JDIMENSION w = owner.cinfo.image_width, h = owner.cinfo.image_height;
  if (w > (1u << 20) || h > (1u << 20) || uint64_t{w} * h > (uint64_t{1} << 30))
    throw fail("an image of at most 2^20 x 2^20 and 2^30 pixels, got " + std::to_string(w) + " x " +
               std::to_string(h));
  cv::Mat img(static_cast<int>(h), static_cast<int>(w), color ? CV_8UC3 : CV_8UC1);
  std::vector<unsigned char> row(static_cast<size_t>(w) * 4);
  const JpegTarget target{img.data, img.step[0], color ? 3 : 1, row.data()};
  if (!JpegDecompress(&owner.cinfo, &err, &target)) throw fail(err.message);
  // libjpeg fills a stream that ends early with grey and only warns; here that is an error.
  if (err.truncated) throw fail("the data ends early (truncated)");
  return img;
}

}  // namespace stepover
