# rackscan-sensing: gRPC 50051, metrics 9151. Config: the image's /etc/rackscan/ copy of deploy/config/sensing.pbtxt.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: sensing
  labels: { app.kubernetes.io/name: sensing }
spec:
  replicas: 1
  selector:
    matchLabels: { app.kubernetes.io/name: sensing }
  template:
    metadata:
      labels: { app.kubernetes.io/name: sensing }
    spec:
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile: { type: RuntimeDefault }
      terminationGracePeriodSeconds: 15
      containers:
        - name: sensing
          image: rackscan-sensing:latest
          imagePullPolicy: IfNotPresent
          command: ["rackscan-sensing"]
          args: ["--config", "/etc/rackscan/sensing.pbtxt", "--listen", "0.0.0.0:50051", "--metrics", "0.0.0.0:9151"]
          ports:
            - { name: grpc, containerPort: 50051, protocol: TCP }
            - { name: metrics, containerPort: 9151, protocol: TCP }
          startupProbe:
            grpc: { port: 50051 }
            periodSeconds: 2
            failureThreshold: 30
          readinessProbe:
            grpc: { port: 50051 }
            periodSeconds: 5
          livenessProbe:
            grpc: { port: 50051 }
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests: { cpu: 250m, memory: 256Mi }
            limits: { cpu: 1, memory: 1Gi }
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: { drop: [ALL] }
          volumeMounts:
            - { name: tmp, mountPath: /tmp }
      volumes:
        - name: tmp
          emptyDir: { medium: Memory, sizeLimit: 64Mi }
---
apiVersion: v1
kind: Service
metadata:
  name: sensing
  labels: { app.kubernetes.io/name: sensing }
spec:
  selector: { app.kubernetes.io/name: sensing }
  ports:
    - { name: grpc, port: 50051, targetPort: grpc, protocol: TCP, appProtocol: grpc }
    - { name: metrics, port: 9151, targetPort: metrics, protocol: TCP, appProtocol: http }
