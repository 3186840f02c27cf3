#include <libfreenect.h>
#include <stdio.h>
#include <stdlib.h>
static int frames=0;
static void cb(freenect_device*d, void*p, uint32_t ts){(void)d;(void)p;(void)ts;frames++;}
int main(){
  static uint16_t buf[640*480];
  for(int round=0; round<3; round++){
    freenect_context*ctx; freenect_device*dev;
    if(freenect_init(&ctx,NULL)<0){printf("init fail\n");return 1;}
    int n=freenect_num_devices(ctx);
    if(freenect_open_device(ctx,&dev,0)<0){printf("open fail round %d (n=%d)\n",round,n);return 1;}
    freenect_set_depth_callback(dev,cb);
    freenect_set_depth_mode(dev,freenect_find_depth_mode(FREENECT_RESOLUTION_MEDIUM,FREENECT_DEPTH_11BIT));
    freenect_set_depth_buffer(dev,buf);
    freenect_start_depth(dev);
    frames=0; int rc;
    while((rc=freenect_process_events(ctx))>=0){}
    printf("round %d: %d frames, rc=%d\n",round,frames,rc);
    freenect_stop_depth(dev); freenect_close_device(dev); freenect_shutdown(ctx);
  }
}
