/* A standalone experiment (own code, not a peer): does the coupled run's 9-point tensor
 * stencil gain from being computed beside the `divide` Aliev-Panfilov kernel, as the
 * rigid run's 5-point stencil does (docs/electrics.md §4, §10)? One thread's band of
 * 100 x 200 nodes, f64, AVX-512 intrinsics. Forms of one step, in calls of 4 rows:
 *   separate:       the tensor rows of a call into a scratch, then the kernel's two passes;
 *   beside pass 2:  each block of 8 cells of the kernel's second pass (the root and the
 *                   divide of the recovery) also computes one lane-shift tensor block of
 *                   the next call's rows;
 *   beside pass 1:  the same in the first pass (the divide v' = N / Q).
 * each with the tensor block loading its neighbours afresh (18 loads), and the first two
 * again with the shifted rows carried from block to block ("carried blocks": 8 loads, as
 * the crate's `fd::lanes`). The kernel is the divide form's
 * arithmetic shape (one divide in the first pass, a root and a divide in the second),
 * not its exact formula; weights are constants. It prints the fastest of 20 rounds of
 * 2000 steps per form, and the tensor rows and the kernel alone (40 rows). AMD EPYC
 * Zen 5 (family 26 model 2), 2026-12-25, six runs of this file: separate 1.14-1.19,
 * beside pass 2 1.31-1.39, beside pass 1 1.46-1.53; carried blocks: separate 1.19-1.23,
 * beside pass 2 1.12-1.18 ns/cell. (Three runs of a build without the `= {0}` below,
 * otherwise the same, gave carried beside pass 2 1.19-1.22 against separate 1.11-1.16.)
 * So the best form beside the kernel is within -2 to +7 % of the best separate form:
 * nothing like the 15 % the 5-point stencil gained in a copy like this one.
 * Build: gcc -O3 -march=native tensor_beside_kernel.c -o tensor_beside_kernel -lm */
#include <immintrin.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#define NX 200
#define NR 100
#define CALL 4
#define L 8
static double *V,*VN,*W,*XF,*YF,*CO,*T0,*T1;
static const double dt=0.02,k=8,a=0.15,eps=0.002,mu1=0.2,mu2=0.3;
static inline __m512d westv(__m512d prev,__m512d cur){return _mm512_castsi512_pd(_mm512_alignr_epi64(_mm512_castpd_si512(cur),_mm512_castpd_si512(prev),7));}
static inline __m512d eastv(__m512d cur,__m512d next){return _mm512_castsi512_pd(_mm512_alignr_epi64(_mm512_castpd_si512(next),_mm512_castpd_si512(cur),1));}
// the stencil's edges E, W, N, S, NE, SW, NW, SE on the shifted rows [here, above, below,
// x_face, corner, corner_below] (west, centre, east) and the y-face rows
static inline __m512d edges(const __m512d *w_, const __m512d *c_, const __m512d *e_, __m512d yf, __m512d yb){
  __m512d c=c_[0], acc=_mm512_mul_pd(c_[3],_mm512_sub_pd(e_[0],c));
  acc=_mm512_fmadd_pd(w_[3],_mm512_sub_pd(w_[0],c),acc);
  acc=_mm512_fmadd_pd(yf,_mm512_sub_pd(c_[1],c),acc);
  acc=_mm512_fmadd_pd(yb,_mm512_sub_pd(c_[2],c),acc);
  acc=_mm512_fmadd_pd(c_[4],_mm512_sub_pd(e_[1],c),acc);
  acc=_mm512_fmadd_pd(w_[5],_mm512_sub_pd(w_[2],c),acc);
  acc=_mm512_fnmadd_pd(w_[4],_mm512_sub_pd(w_[1],c),acc);
  acc=_mm512_fnmadd_pd(c_[5],_mm512_sub_pd(e_[2],c),acc);
  return acc;
}
// tensor block q of row j (periodic rows j-1, j+1 inside the band for simplicity)
static inline __m512d tblock(int j,int q){
  int jm=(j+NR-1)%NR, jp=(j+1)%NR; const double* rows[6]={V+j*NX,V+jp*NX,V+jm*NX,XF+j*NX,CO+j*NX,CO+jm*NX};
  __m512d w_[6],c_[6],e_[6];
  for(int r=0;r<6;r++){const double*x=rows[r]; __m512d c=_mm512_loadu_pd(x+q*L);
    __m512d p= q? _mm512_loadu_pd(x+(q-1)*L): _mm512_loadu_pd(x+NX-L);
    __m512d n= q<NX/L-1? _mm512_loadu_pd(x+(q+1)*L): _mm512_loadu_pd(x);
    w_[r]=westv(p,c); c_[r]=c; e_[r]=eastv(c,n);}
  __m512d yf=_mm512_loadu_pd(YF+j*NX+q*L), yb=_mm512_loadu_pd(YF+jm*NX+q*L);
  return edges(w_,c_,e_,yf,yb);
}
static inline void pass1(int i0,int n,const double*terms){
  __m512d DT=_mm512_set1_pd(dt),K=_mm512_set1_pd(dt*k),A=_mm512_set1_pd(a),ONE=_mm512_set1_pd(1);
  for(int i=0;i<n;i+=L){__m512d v=_mm512_loadu_pd(V+i0+i),w=_mm512_loadu_pd(W+i0+i),s=_mm512_loadu_pd(terms+i);
    __m512d N=_mm512_fmadd_pd(DT,_mm512_fnmadd_pd(v,w,s),v);
    __m512d Q=_mm512_fmadd_pd(_mm512_mul_pd(K,_mm512_sub_pd(v,A)),_mm512_sub_pd(v,ONE),ONE);
    _mm512_storeu_pd(VN+i0+i,_mm512_div_pd(N,Q));}
}
static inline void second(int idx){
  __m512d vn=_mm512_loadu_pd(VN+idx),w=_mm512_loadu_pd(W+idx);
  __m512d c=_mm512_mul_pd(_mm512_set1_pd(k),_mm512_mul_pd(vn,_mm512_sub_pd(vn,_mm512_set1_pd(a+1))));
  __m512d p=_mm512_add_pd(_mm512_set1_pd(mu2),vn);
  __m512d Aq=_mm512_set1_pd(dt*mu1);
  __m512d B=_mm512_fmadd_pd(p,_mm512_set1_pd(1+dt*eps),_mm512_mul_pd(Aq,c));
  __m512d C=_mm512_mul_pd(p,_mm512_fmsub_pd(_mm512_set1_pd(dt*eps),c,w));
  __m512d disc=_mm512_fnmadd_pd(_mm512_mul_pd(_mm512_set1_pd(4),Aq),C,_mm512_mul_pd(B,B));
  __m512d wn=_mm512_div_pd(_mm512_mul_pd(_mm512_set1_pd(-2),C),_mm512_add_pd(B,_mm512_sqrt_pd(disc)));
  _mm512_storeu_pd(W+idx,wn);
}
static void trows(int r0,int r1,double*out){for(int j=r0;j<r1;j++)for(int q=0;q<NX/L;q++)_mm512_storeu_pd(out+(j-r0)*NX+q*L,tblock(j,q));}
static void step_inter1(void){
  double*cur=T0,*nxt=T1; trows(0,CALL,cur);
  __m512d DT=_mm512_set1_pd(dt),K=_mm512_set1_pd(dt*k),A=_mm512_set1_pd(a),ONE=_mm512_set1_pd(1);
  for(int r0=0;r0<NR;r0+=CALL){int r1=r0+CALL; int i0=r0*NX;
    for(int b=0;b<CALL*NX/L;b++){int i=b*L; __m512d v=_mm512_loadu_pd(V+i0+i),w=_mm512_loadu_pd(W+i0+i),s=_mm512_loadu_pd(cur+i);
      __m512d N=_mm512_fmadd_pd(DT,_mm512_fnmadd_pd(v,w,s),v);
      __m512d Q=_mm512_fmadd_pd(_mm512_mul_pd(K,_mm512_sub_pd(v,A)),_mm512_sub_pd(v,ONE),ONE);
      _mm512_storeu_pd(VN+i0+i,_mm512_div_pd(N,Q));
      if(r1<NR){int j=r1+b/(NX/L),q=b%(NX/L); _mm512_storeu_pd(nxt+b*L,tblock(j,q));}}
    for(int i=0;i<CALL*NX;i+=L) second(r0*NX+i);
    double*t=cur;cur=nxt;nxt=t;}
  double*t=V;V=VN;VN=t;
}
static void step_separate(void){
  for(int r0=0;r0<NR;r0+=CALL){trows(r0,r0+CALL,T0); pass1(r0*NX,CALL*NX,T0); for(int i=0;i<CALL*NX;i+=L) second(r0*NX+i);}
  double*t=V;V=VN;VN=t;
}
static void step_inter(void){
  double*cur=T0,*nxt=T1; trows(0,CALL,cur);
  for(int r0=0;r0<NR;r0+=CALL){pass1(r0*NX,CALL*NX,cur);
    int r1=r0+CALL;
    if(r1<NR){for(int b=0;b<CALL*NX/L;b++){second(r0*NX+b*L); int j=r1+b/(NX/L),q=b%(NX/L); _mm512_storeu_pd(nxt+b*L,tblock(j,q));}}
    else for(int i=0;i<CALL*NX;i+=L) second(r0*NX+i);
    double*t=cur;cur=nxt;nxt=t;}
  double*t=V;V=VN;VN=t;
}
/* The same block with the shifted rows carried from the previous block of the row
 * (`fd::lanes`' form): 6 loads of the next blocks and 2 of the y-face rows per block. */
typedef struct { __m512d prev[6], cur[6]; const double *rows[6]; int j; } Carry;
static inline void carry_start(Carry *c, int j){
  int jm=(j+NR-1)%NR, jp=(j+1)%NR; const double* rows[6]={V+j*NX,V+jp*NX,V+jm*NX,XF+j*NX,CO+j*NX,CO+jm*NX};
  c->j=j; for(int r=0;r<6;r++){c->rows[r]=rows[r]; c->prev[r]=_mm512_loadu_pd(rows[r]+NX-L); c->cur[r]=_mm512_loadu_pd(rows[r]);}
}
static inline __m512d tblock_carry(Carry *cs,int q){
  int j=cs->j, jm=(j+NR-1)%NR; __m512d w_[6],c_[6],e_[6];
  for(int r=0;r<6;r++){__m512d n= q<NX/L-1? _mm512_loadu_pd(cs->rows[r]+(q+1)*L): _mm512_loadu_pd(cs->rows[r]);
    w_[r]=westv(cs->prev[r],cs->cur[r]); c_[r]=cs->cur[r]; e_[r]=eastv(cs->cur[r],n); cs->prev[r]=cs->cur[r]; cs->cur[r]=n;}
  __m512d yf=_mm512_loadu_pd(YF+j*NX+q*L), yb=_mm512_loadu_pd(YF+jm*NX+q*L);
  return edges(w_,c_,e_,yf,yb);
}
static void trows_carry(int r0,int r1,double*out){Carry cs; for(int j=r0;j<r1;j++){carry_start(&cs,j); for(int q=0;q<NX/L;q++)_mm512_storeu_pd(out+(j-r0)*NX+q*L,tblock_carry(&cs,q));}}
static void step_inter_carry(void){
  double*cur=T0,*nxt=T1; trows_carry(0,CALL,cur); Carry cs = {0};
  for(int r0=0;r0<NR;r0+=CALL){pass1(r0*NX,CALL*NX,cur);
    int r1=r0+CALL;
    if(r1<NR){for(int b=0;b<CALL*NX/L;b++){second(r0*NX+b*L); int j=r1+b/(NX/L),q=b%(NX/L); if(!q) carry_start(&cs,j); _mm512_storeu_pd(nxt+b*L,tblock_carry(&cs,q));}}
    else for(int i=0;i<CALL*NX;i+=L) second(r0*NX+i);
    double*t=cur;cur=nxt;nxt=t;}
  double*t=V;V=VN;VN=t;
}
static void step_separate_carry(void){
  for(int r0=0;r0<NR;r0+=CALL){trows_carry(r0,r0+CALL,T0); pass1(r0*NX,CALL*NX,T0); for(int i=0;i<CALL*NX;i+=L) second(r0*NX+i);}
  double*t=V;V=VN;VN=t;
}
static double now(){struct timespec t;clock_gettime(CLOCK_MONOTONIC,&t);return t.tv_sec+t.tv_nsec*1e-9;}
int main(int argc,char**argv){int N=NX*NR; _mm_setcsr(_mm_getcsr()|0x8040);
  double**arrs[]={&V,&VN,&W,&XF,&YF,&CO,&T0,&T1};for(int i=0;i<8;i++)*arrs[i]=aligned_alloc(64,N*8);
  srand(1);for(int i=0;i<N;i++){V[i]=0.5*rand()/RAND_MAX;W[i]=0.5*rand()/RAND_MAX;XF[i]=2;YF[i]=1;CO[i]=0.1;VN[i]=0;}
  int steps=2000; double best[5]={1e9,1e9,1e9,1e9,1e9};
  {double bt=1e9,bk=1e9; for(int r=0;r<10;r++){double t=now(); for(int s=0;s<steps;s++) trows(0,CALL,T0), trows(4,8,T1), trows(8,12,T0), trows(12,16,T1), trows(16,20,T0), trows(20,24,T1), trows(24,28,T0), trows(28,32,T1), trows(32,36,T0), trows(36,40,T1); double e=(now()-t)/steps/(40*NX)*1e9; if(e<bt)bt=e;
   t=now(); for(int s=0;s<steps;s++) for(int r0=0;r0<40;r0+=CALL){pass1(r0*NX,CALL*NX,T0); for(int i=0;i<CALL*NX;i+=L) second(r0*NX+i);} e=(now()-t)/steps/(40*NX)*1e9; if(e<bk)bk=e;}
   printf("tensor only %.3f ns/cell, kernel only %.3f ns/cell\n",bt,bk);}
  for(int round=0;round<20;round++)for(int m=0;m<5;m++){double t=now();for(int s=0;s<steps;s++){ if(m==4) step_inter_carry(); else if(m==3) step_separate_carry(); else if(m==2) step_inter1(); else if(m) step_inter(); else step_separate();
      // keep values bounded
      if((s&63)==0) for(int i=0;i<N;i++){if(!(V[i]>-1&&V[i]<2))V[i]=0.3; if(!(W[i]>-1&&W[i]<3))W[i]=0.2;}}
    double e=(now()-t)/steps/N*1e9; if(e<best[m])best[m]=e;}
  printf("separate %.3f, beside pass 2 %.3f, beside pass 1 %.3f; carried blocks: separate %.3f, beside pass 2 %.3f ns/cell\n",best[0],best[1],best[2],best[3],best[4]);
}
