// Repro for pmilc_gcc_vptr_pmf_workaround (cmake/PmilcWarnings.cmake): GCC 12.2 with
// -fsanitize=vptr evaluates the pointer-to-member-function call in call() on the wrong object
// (the shape of lcm-cpp's LCMMHSubscription::cb_func). Valid C++; not built by the project.
//   g++ -std=c++20 -O1 -fsanitize=undefined gcc-vptr-pmf-repro.cpp && ./a.out
//     → "member access within misaligned address 0x000000000001 for type 'struct Sub'" (-O0:
//       "null pointer of type 'struct Sub'", -O2: "... which does not point to an object of type")
//   add -fno-sanitize=vptr, or use clang++ -fsanitize=undefined → "n=3", exit 0.
#include <cstdio>
struct Base { virtual ~Base() {} };
struct Handler { int n = 0; void on(int m) { n += m; } };
struct Sub : Base {
  Handler* handler;
  void (Handler::*method)(int);
};
__attribute__((noinline)) void call(Sub* s) { (s->handler->*s->method)(3); }
int main() {
  Handler h;
  Sub s;
  s.handler = &h;
  s.method = &Handler::on;
  call(&s);
  std::printf("n=%d\n", h.n);
  return h.n == 3 ? 0 : 1;
}
